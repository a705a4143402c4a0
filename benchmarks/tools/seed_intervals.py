"""The bootstrap's interval beside Student's t over seeds, for experiment folders already run.

    .venv/bin/python benchmarks/tools/seed_intervals.py FOLDER [FOLDER ...] [--base "BC (self-imitation)"]

With three pipeline seeds the hierarchical bootstrap has 10 distinct seed resamples and never
reaches past the most extreme seed, so its 95% interval covers the mean over seeds far less often
than 95% when the effect varies by seed (tests/test_stats.py measures 77% against the t interval's
95% in a simulation). This prints, for each folder, task and method, the difference from the base
on the shared test rollouts with both intervals and whether each excludes 0, so a reader can see
which earlier "excludes 0" survive. Reads the folders only (a pooled view: `olaf report A B --out
C`, then pass C).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from olaf.experiments.report import collect_results, open_report, paired_cells


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", type=Path, nargs="+")
    parser.add_argument("--base", default=None, help="the method differences are taken from (default: the first)")
    args = parser.parse_args()
    print("| Folder | Task | Method | Seeds | Mean | Bootstrap 95% | t over seeds 95% | Excludes 0 (boot / t) |")
    print("|---|---|---|---|---|---|---|---|")
    for folder in args.folders:
        config, layout = open_report(folder)
        results = collect_results(config, layout)
        base = args.base or config.methods[0].name
        for task in config.tasks:
            cells = {m.name: {c["seed"]: c for c in results["cells"] if c["task"] == task and c["method"] == m.name}
                     for m in config.methods}
            if base not in cells:
                raise SystemExit(f"{folder}: no method named {base!r}; it has {list(cells)}")
            for name, by_seed in cells.items():
                if name == base:
                    continue
                d = paired_cells(by_seed, cells[base])
                if d is None:
                    print(f"| {folder.name} | {task} | {name} | - | no shared test rollouts | | | |")
                    continue

                boot, t = (d.low, d.high), (d.t_low, d.t_high)
                print(f"| {folder.name} | {task} | {name} | {d.seeds} | {d.mean:+.1f} "
                      f"| [{boot[0]:+.1f}, {boot[1]:+.1f}] | [{t[0]:+.1f}, {t[1]:+.1f}] "
                      f"| {_excludes_zero(*boot)} / {_excludes_zero(*t)} |")


def _excludes_zero(low: float, high: float) -> str:
    return "yes" if low > 0 or high < 0 else "no"


if __name__ == "__main__":
    main()
