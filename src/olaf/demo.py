"""``make demo``: run the pipeline as far as it exists, end to end on Can, and say what it did.

Today: scripted-expert demonstrations (robomimic-layout HDF5, validated), a pretrained BC policy
with the task's calibrated defaults, its success rate over seeded rollouts, and interaction
episodes in which the simulated user stops the policy and corrects it (long feedback), stored
with their labels. The LLM relabeling and retraining stages come next.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from olaf.data.hdf5 import iter_episodes
from olaf.data.validate import check_dataset
from olaf.envs import make_env
from olaf.interact import InteractConfig, interact
from olaf.pretrain import pretrain, pretrain_defaults


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m olaf.demo", description=__doc__)
    parser.add_argument("--out", default="demo_out", help="output folder (default demo_out)")
    parser.add_argument("--task", default="can")
    parser.add_argument("--eval-n", type=int, default=30, help="evaluation rollouts (default 30)")
    parser.add_argument("--interactions", type=int, default=20, help="interaction episodes (default 20)")
    args = parser.parse_args(argv)
    start = time.time()
    out = Path(args.out) / args.task
    out.mkdir(parents=True, exist_ok=True)
    settings = pretrain_defaults(args.task)
    print(f"olaf demo on {args.task}: {settings.demos} expert demos (noise {settings.noise}, jitter "
          f"{settings.jitter}), {settings.policy} ({settings.preset}) for {settings.epochs} epochs\n")
    print("1/3 demonstrations and pretraining")
    metrics = pretrain(args.task, out, seed=0, eval_n=args.eval_n, workers=2, overwrite=True)
    report = check_dataset(out / "demos.hdf5")
    print(f"    validated: {report.summary()}")
    print(f"2/3 pretrained policy: success {metrics['last_success_rate']:.0%} over {args.eval_n} rollouts "
          f"(calibrated target 30-75%)")
    print(f"3/3 {args.interactions} interaction episodes with the simulated user (long feedback, verbal only)")
    config = InteractConfig(task=args.task, policy=str(out / "policy"), feedback="long", n=args.interactions)
    summary = interact(config, out / "interactions.hdf5", overwrite=True)
    check_dataset(out / "interactions.hdf5")
    print(f"    {summary.text()}\n")
    print("| episode | steps | stopped at | mistake | correction |")
    print("|---|---|---|---|---|")
    for name, episode in iter_episodes(out / "interactions.hdf5"):
        table = episode.tables["corrections"]
        for step, mistake, text in zip(table["step"], table["mistake"], table["text"]):
            print(f"| {name} | {len(episode)} | {step} | {mistake} | {text} |")
    stops = [e for _, e in iter_episodes(out / "interactions.hdf5") if e.attrs["stops"]]
    if stops:
        table = stops[0].tables["corrections"]
        print(f"\nWhat the LLM critic will read at the first stop ({table['text'][0]!r}):\n")
        env = make_env(args.task)
        print(env.task_text())
        print()
        print(table["state_text"][0])
        env.close()
    print(f"\nEverything is in {out}/ ({time.time() - start:.0f} s). Next stages (not yet in the demo): "
          "LLM relabeling of the 15 steps before each stop, retraining, BC vs OLAF table.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
