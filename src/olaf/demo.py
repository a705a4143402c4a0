"""``make demo``: run what the pipeline has so far, end to end, and say what it did.

Today that is the foundation stage: for each task, collect scripted-expert demonstrations into
robomimic-layout HDF5, validate the file, and print a summary table with each task's textualized
state (what the LLM critic will read). Later stages extend this into the full OLAF loop.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from olaf.collect import CollectConfig, collect_demos
from olaf.data.validate import check_dataset
from olaf.envs import TASKS, make_env


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m olaf.demo", description=__doc__)
    parser.add_argument("--out", default="demo_out", help="output folder (default demo_out)")
    parser.add_argument("--n", type=int, default=10, help="demos per task (default 10)")
    parser.add_argument("--tasks", nargs="+", default=TASKS.names(), help="tasks to run")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"olaf demo: collecting {args.n} scripted-expert demos for each of {', '.join(args.tasks)}\n")
    rows = []
    for task in args.tasks:
        path = out / f"{task}_demos.hdf5"
        summary = collect_demos(CollectConfig(task=task, n=args.n, seed=0), path, overwrite=True)
        report = check_dataset(path)
        rows.append((task, summary, report))
        print(f"  {summary.text()}\n  validated: {report.summary()}\n")
    print("| task | demos | expert success | mean length | horizon | samples | seconds |")
    print("|---|---|---|---|---|---|---|")
    for task, summary, report in rows:
        horizon = TASKS.load(task).default_horizon
        print(f"| {task} | {summary.kept} | {summary.successes}/{summary.attempts} | "
              f"{summary.mean_length:.0f} | {horizon} | {report.samples} | {summary.seconds:.0f} |")
    env = make_env(args.tasks[0])
    env.reset(seed=0)
    print(f"\nWhat the LLM critic reads for {args.tasks[0]} (context, then state at reset):\n")
    print(env.task_text())
    print()
    print(env.state_text())
    env.close()
    print(f"\nDatasets are in {out}/ (check one with: olaf validate {out}/{args.tasks[0]}_demos.hdf5).")
    print("Not yet in the demo: policy training, interaction, LLM relabeling (later pipeline stages).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
