"""Find the demo count and quality that give a pretrained policy with 30-75% success.

    .venv/bin/python benchmarks/calibrate.py --task can --grid 10:0.0:0.0 20:0.3:0.01 [--eval-n 50]

Each grid point is DEMOS:NOISE:JITTER. For each: collect demos with the scripted expert at that
quality, train the task's default pretraining policy, evaluate it, and report success and where
the failed rollouts ended (their final task stage), which is what a user would correct.
"""

from __future__ import annotations

import argparse
import collections
import json
import time
from pathlib import Path

from olaf.collect import CollectConfig, collect_demos
from olaf.envs import TASKS
from olaf.evaluate import evaluate
from olaf.train import TrainConfig, train


def run_point(task: str, n: int, noise: float, jitter: float, args: argparse.Namespace, root: Path) -> dict:
    name = f"{task}_n{n}_noise{noise}_jitter{jitter}_seed{args.seed}"
    folder = root / name
    folder.mkdir(parents=True, exist_ok=True)
    demos = folder / "demos.hdf5"
    t0 = time.time()
    if not demos.exists():
        collect_demos(CollectConfig(task=task, n=n, seed=args.seed * 1000, noise=noise, jitter=jitter), demos,
                      progress=False)
    config = TrainConfig(data=[str(demos)], policy=args.policy, preset="cpu", epochs=args.epochs,
                         steps_per_epoch=args.steps_per_epoch, seed=args.seed)
    train(config, folder / "run", overwrite=True, progress=False)
    result = evaluate(folder / "run", task, n=args.eval_n, workers=args.workers, progress=False)
    failures = collections.Counter(e["final_stage"] for e in result.episodes if not e["success"])
    row = {"task": task, "demos": n, "noise": noise, "jitter": jitter, "seed": args.seed,
           "success_rate": result.success_rate, "successes": result.successes, "n": result.n,
           "failed_in_stage": dict(failures), "seconds": time.time() - t0}
    (folder / "calibration.json").write_text(json.dumps(row, indent=2))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", required=True, choices=TASKS.names())
    parser.add_argument("--grid", nargs="+", required=True, help="DEMOS:NOISE:JITTER points")
    parser.add_argument("--policy", default="mlp-gmm")
    parser.add_argument("--epochs", type=int, default=20)
    parser.add_argument("--steps-per-epoch", type=int, default=200)
    parser.add_argument("--eval-n", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--root", default="runs/calibration")
    args = parser.parse_args()
    print("| task | demos | noise | jitter | success | failed rollouts ended in stage | seconds |")
    print("|---|---|---|---|---|---|---|")
    for point in args.grid:
        n, noise, jitter = point.split(":")
        row = run_point(args.task, int(n), float(noise), float(jitter), args, Path(args.root))
        stages = ", ".join(f"{k} {v}" for k, v in sorted(row["failed_in_stage"].items(), key=lambda kv: -kv[1]))
        print(f"| {row['task']} | {row['demos']} | {row['noise']} | {row['jitter']} | "
              f"{row['successes']}/{row['n']} = {row['success_rate']:.0%} | {stages or '-'} | {row['seconds']:.0f} |",
              flush=True)


if __name__ == "__main__":
    main()
