"""``make demo``: run the pipeline as far as it exists, end to end on Can, and say what it did.

Today: scripted-expert demonstrations (robomimic-layout HDF5, validated), a pretrained BC policy
with the task's calibrated defaults, its success rate over seeded rollouts, and interaction
episodes in which the simulated user stops the policy and corrects it (long feedback), stored
with their labels, and the relabeling of the 15 steps before each stop by the embedded (offline)
critic. Retraining and the BC vs OLAF table come next.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from olaf.critic.intent import ONEDIM_MOVES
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
    print("1/4 demonstrations and pretraining")
    metrics = pretrain(args.task, out, seed=0, eval_n=args.eval_n, workers=2, overwrite=True)
    report = check_dataset(out / "demos.hdf5")
    print(f"    validated: {report.summary()}")
    print(f"2/4 pretrained policy: success {metrics['last_success_rate']:.0%} over {args.eval_n} rollouts "
          f"(calibrated target 30-75%)")
    print(f"3/4 {args.interactions} interaction episodes with the simulated user (long feedback, verbal only)")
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
    print("\n4/4 relabeling the 15 steps before each stop with the embedded critic (offline, no key)")
    from olaf.relabel import RelabelConfig, audit_path, relabel

    relabeled = relabel(out / "interactions.hdf5", out / "relabeled.hdf5",
                        RelabelConfig(critic="embedded", cache_dir=str(out / "critic_cache")), overwrite=True)
    check_dataset(out / "relabeled.hdf5")
    print(f"    {relabeled.text()}\n")
    print("| correction | intent read | chosen move | gripper |")
    print("|---|---|---|---|")
    for line in audit_path(out / "relabeled.hdf5").read_text().splitlines():
        record = json.loads(line)
        decision, intent = record["decision"], record["audit"].get("intent") or {}
        move = ONEDIM_MOVES[decision["index"]] if decision["ok"] else None
        what = f"{intent.get('motion')}" + (f" ({intent['target']})" if intent.get("target") else "")
        grip = {None: "-", -1.0: "open", 1.0: "close"}.get(decision["grip"], "-")
        chosen = f"{'+' if move[1] > 0 else '-'}{move[0]}" if move else f"failed: {decision['error']}"
        print(f"| {record['correction']} | {intent.get('gripper')}, {what} | {chosen} | {grip} |")
    print(f"\nEverything is in {out}/ ({time.time() - start:.0f} s). Next stage (not yet in the demo): "
          "retraining on demos + relabeled data, BC vs OLAF table.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
