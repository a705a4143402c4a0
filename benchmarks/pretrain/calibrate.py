"""Find the demo count and quality that give a pretrained policy with 30-75% success.

    .venv/bin/python benchmarks/pretrain/calibrate.py --task can --grid 10:0.0:0.0 20:0.3:0.01 \
        [--eval-n 50] [--seeds 0 1 2]

Each grid point is DEMOS:NOISE:JITTER. For each point and seed: collect demos with the scripted
expert at that quality, pretrain exactly as `olaf experiment` does for that seed, evaluate it, and report
success and where the failed rollouts ended (their final task stage), which is what a user would
correct. With several seeds each point also gets a line of its mean and spread over seeds: the
pipeline's pretrained policy differs by seed, so a point chosen on one seed may fail far more or
less often on another. A finished point (its `calibration.json`, written last) is reused when
run again with the same settings, so an interrupted grid resumes; `--fresh` redoes it.
"""

from __future__ import annotations

import argparse
import collections
import json
import statistics
import time
from pathlib import Path

from olaf.envs import TASKS
from olaf.evaluate import evaluate
from olaf.files import write_json
from olaf.pretrain import pretrain


def run_point(task: str, n: int, noise: float, jitter: float, seed: int, args: argparse.Namespace,
              root: Path) -> dict:
    name = f"{task}_n{n}_noise{noise}_jitter{jitter}_seed{seed}"
    folder = root / name
    done = folder / "calibration.json"
    key = {"policy": args.policy, "epochs": args.epochs, "steps_per_epoch": args.steps_per_epoch, "eval_n": args.eval_n}
    if done.exists() and not args.fresh:
        # written only after the point's pretrain and evaluation finished, with the settings it ran under
        row = json.loads(done.read_text())
        if row.get("settings") == key:
            return row
    t0 = time.time()
    # olaf.pretrain.pretrain is what an experiment's pretrain stage runs, so a point on seed s
    # gives the very policy an experiment with that `pretrain` setting trains for seed s.
    settings = {"demos": n, "noise": noise, "jitter": jitter}
    settings.update({name: value for name, value in key.items() if name != "eval_n" and value is not None})
    pretrain(task, folder, seed=seed, eval_n=0, overwrite=True, progress=False, **settings)
    result = evaluate(folder / "policy", task, n=args.eval_n, workers=args.workers, progress=False)
    failures = collections.Counter(e["final_stage"] for e in result.episodes if not e["success"])
    row = {"task": task, "demos": n, "noise": noise, "jitter": jitter, "seed": seed,
           "success_rate": result.success_rate, "successes": result.successes, "n": result.n,
           "failed_in_stage": dict(failures), "seconds": time.time() - t0, "settings": key}
    write_json(done, row)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", required=True, choices=TASKS.names())
    parser.add_argument("--grid", nargs="+", required=True, help="DEMOS:NOISE:JITTER points")
    parser.add_argument("--policy", help="pretraining policy (default: the task's, olaf.envs.base.PretrainDefaults)")
    parser.add_argument("--epochs", type=int, help="default: the task's")
    parser.add_argument("--steps-per-epoch", type=int, help="default: the task's")
    parser.add_argument("--eval-n", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0],
                        help="pipeline seeds to calibrate on (demos use seed x 1000, as olaf experiment)")
    parser.add_argument("--root", default="runs/calibration")
    parser.add_argument("--fresh", action="store_true",
                        help="redo points whose calibration.json exists (default: reuse a finished point run with "
                             "the same settings)")
    args = parser.parse_args()
    points = [parse_point(point, parser) for point in args.grid]
    print("| task | demos | noise | jitter | seed | success | failed rollouts ended in stage | seconds |")
    print("|---|---|---|---|---|---|---|---|")
    for n, noise, jitter in points:
        rates = []
        for seed in args.seeds:
            row = run_point(args.task, n, noise, jitter, seed, args, Path(args.root))
            rates.append(row["success_rate"])
            stages = ", ".join(f"{k} {v}" for k, v in sorted(row["failed_in_stage"].items(), key=lambda kv: -kv[1]))
            print(f"| {row['task']} | {n} | {noise} | {jitter} | {seed} | "
                  f"{row['successes']}/{row['n']} = {row['success_rate']:.0%} | {stages or '-'} | "
                  f"{row['seconds']:.0f} |", flush=True)
        if len(rates) > 1:
            print(f"| {args.task} | {n} | {noise} | {jitter} | all {len(rates)} | mean {statistics.mean(rates):.0%}, "
                  f"std {statistics.stdev(rates):.0%}, range {min(rates):.0%}-{max(rates):.0%} | | |", flush=True)


def parse_point(point: str, parser: argparse.ArgumentParser) -> tuple[int, float, float]:
    """DEMOS:NOISE:JITTER, or a usage error naming the point."""
    try:
        n, noise, jitter = point.split(":")
        parsed = int(n), float(noise), float(jitter)
    except ValueError:
        parser.error(f"--grid point {point!r} is not DEMOS:NOISE:JITTER (e.g. 20:0.3:0.01)")
    if parsed[0] < 1 or parsed[1] < 0 or parsed[2] < 0:
        parser.error(f"--grid point {point!r}: DEMOS must be >= 1, NOISE and JITTER >= 0")
    return parsed


if __name__ == "__main__":
    main()
