"""How much of a comparison is the training seed: an experiment folder of several-run cells
(``retrain.train_runs`` > 1), read run by run.

    .venv/bin/python benchmarks/development/train_runs_spread.py RUNS_FOLDER [--base "BC (self-imitation)"]

Prints, per task: each cell's test rate per training run and their spread (std over runs, the
training seed's share of a cell's noise), the pooled within-cell std beside the std over pipeline
seeds of the cells' means, and each method minus the base, paired by test rollout, once as if
each cell had been its run j alone (what a one-run experiment with that training seed would have
reported) and once with the runs averaged (what the report prints). Reads the folder only.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from olaf.experiments.report import collect_results, open_report, paired_cells


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--base", default=None, help="the method differences are taken from (default: the first)")
    args = parser.parse_args()
    config, layout = open_report(args.folder)
    runs = config.retrain.train_runs
    if runs < 2:
        raise SystemExit(f"{args.folder}: its cells have one training run each (retrain.train_runs {runs})")
    results = collect_results(config, layout)
    base = args.base or config.methods[0].name
    for task in config.tasks:
        cells = {m.name: {c["seed"]: c for c in results["cells"] if c["task"] == task and c["method"] == m.name}
                 for m in config.methods}
        print(f"\n{task}: test success per training run (%), {runs} runs per cell\n")
        print("| Method | Seed | " + " | ".join(f"run {j}" for j in range(runs)) + " | mean | std over runs |")
        print("|---|---|" + "---|" * (runs + 2))
        within, between = [], []
        for name, by_seed in cells.items():
            for seed, cell in sorted(by_seed.items()):
                rates = 100 * np.array([r["test_success_rate"] for r in cell["train_runs"]])
                within.append(rates.std(ddof=1))
                print(f"| {name} | {seed} | " + " | ".join(f"{r:.0f}" for r in rates)
                      + f" | {rates.mean():.1f} | {rates.std(ddof=1):.1f} |")
            means = [100 * c["test_success_rate"] for c in by_seed.values()]
            if len(means) > 1:
                between.append(np.std(means, ddof=1))
        print(f"\nstd over training runs within a cell, pooled (root mean square): "
              f"{np.sqrt(np.mean(np.square(within))):.1f} points over {len(within)} cells; "
              f"std over pipeline seeds of a method's cell means, pooled: "
              f"{np.sqrt(np.mean(np.square(between))):.1f} points" if between else "")
        print(f"\nminus {base}, points [95% interval], paired by test rollout:\n")
        print("| Method | " + " | ".join(f"run {j} alone" for j in range(runs)) + " | runs averaged |")
        print("|---|" + "---|" * (runs + 1))
        for name, by_seed in cells.items():
            if name == base:
                continue
            row = []
            for j in range(runs):
                alone = {s: c["train_runs"][j] for s, c in by_seed.items()}
                base_alone = {s: c["train_runs"][j] for s, c in cells[base].items()}
                paired = paired_cells(alone, base_alone)
                row.append(paired.text() if paired else "-")
            paired = paired_cells(by_seed, cells[base])
            print(f"| {name} | " + " | ".join(row) + f" | {paired.text() if paired else '-'} |")


if __name__ == "__main__":
    main()
