"""Every saved checkpoint of a validation-chosen cell's training runs, scored on the cell's test rollouts.

    .venv/bin/python benchmarks/development/score_checkpoints.py RUN_FOLDER --task square --seed 94 \
        --out benchmarks/results/development/<archive>/checkpoints.json [--epochs 20] [--workers 2]

A cell whose runs choose their checkpoint on validation rollouts scores only the chosen one on the
test rollouts. This scores the others (``epoch_10.pt``, ``epoch_20.pt``, ...) on the same test
rollouts (``olaf.seeds.EVAL_SEED_BASE``, the experiment's ``test_n``), so that "always epoch E"
can be read beside "chosen on validation" on the same runs: what a fixed schedule would have given,
with no selection noise. Nothing is chosen on these scores; they are read after the cell finished.

The chosen checkpoint's outcomes come from the run's ``test.done.json``. Before scoring anything,
the first run's chosen checkpoint is rolled out again and must give the same outcomes, rollout by
rollout (or the script stops: the scores would not pair). Results go to ``--out`` as a list of
``{"method", "run", "epoch", "chosen", "test_success_rate", "test_outcomes"}`` and are written after
each checkpoint, so an interrupted run resumes. Prints, per method and epoch, the runs' rates, mean
and std beside the validation choice's, and the difference from it paired by test rollout (each
rollout's success averaged over the runs; bootstrap 95% over the rollouts). With ``--table`` it only
prints the table of an existing ``--out`` file.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np

from olaf.evaluate import Rollouts, evaluate
from olaf.experiments.layout import Layout
from olaf.experiments.report import load_saved_config
from olaf.files import write_json
from olaf.seeds import EVAL_SEED_BASE
from olaf.stats import paired_bootstrap


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--task", required=True)
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--epochs", type=int, nargs="*", default=None,
                        help="score only these checkpoints (default: every one saved)")
    parser.add_argument("--table", action="store_true", help="print the table of an existing --out file only")
    args = parser.parse_args()
    if args.table:
        print_table(json.loads(args.out.read_text()))
        return
    config = load_saved_config(args.folder)
    n = config.retrain.test_n
    layout = Layout(args.folder)
    rows = json.loads(args.out.read_text()) if args.out.exists() else []
    have = {(r["method"], r["run"], r["epoch"]) for r in rows}
    rollouts = Rollouts(workers=args.workers)
    verified = False
    for method in config.methods:
        if config.selection(method) != "validation":
            continue
        for j in range(config.retrain.train_runs):
            run = layout.train_run_dir(args.task, args.seed, method.slug, j)
            if not (run / "test.done.json").exists():
                raise SystemExit(f"{run}: the training run has no test score yet (is the cell finished?)")
            chosen = json.loads((run / "test.done.json").read_text())
            if (method.name, j, chosen["selected_epoch"]) not in have:
                rows.append({"method": method.name, "run": j, "epoch": chosen["selected_epoch"], "chosen": True,
                             "test_success_rate": chosen["test_success_rate"],
                             "test_outcomes": chosen["test_outcomes"]})
                have.add((method.name, j, chosen["selected_epoch"]))
            for path in sorted(run.glob("epoch_*.pt"), key=lambda p: int(re.findall(r"\d+", p.stem)[0])):
                epoch = int(re.findall(r"\d+", path.stem)[0])
                if (method.name, j, epoch) in have or (args.epochs and epoch not in args.epochs):
                    continue
                if not verified:
                    again = evaluate(run / f"epoch_{chosen['selected_epoch']}.pt", args.task, n=n,
                                     seed=EVAL_SEED_BASE, progress=False, rollouts=rollouts)
                    outcomes = [int(e["success"]) for e in again.episodes]
                    if outcomes != chosen["test_outcomes"]:
                        raise SystemExit(f"{run}: the chosen checkpoint rolled out again gives other outcomes "
                                         f"({again.success_rate:.2f} against {chosen['test_success_rate']:.2f}): "
                                         "scores from this machine would not pair with the cell's")
                    verified = True
                result = evaluate(path, args.task, n=n, seed=EVAL_SEED_BASE, progress=False, rollouts=rollouts)
                rows.append({"method": method.name, "run": j, "epoch": epoch, "chosen": False,
                             "test_success_rate": result.success_rate,
                             "test_outcomes": [int(e["success"]) for e in result.episodes]})
                have.add((method.name, j, epoch))
                write_json(args.out, rows)
                print(f"{method.name} run {j} epoch {epoch}: {result.success_rate:.0%}", flush=True)
    write_json(args.out, rows)
    print_table(rows)


def print_table(rows: list[dict]) -> None:
    print("| method | checkpoint | test success per run (%) | mean | std | minus the validation choice |")
    print("|---|---|---|---|---|---|")
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        runs = sorted({r["run"] for r in mine})
        cells = {"chosen on validation": [next(r for r in mine if r["run"] == j and r["chosen"]) for j in runs]}
        for epoch in sorted({r["epoch"] for r in mine}):
            picked = [next((r for r in mine if r["run"] == j and r["epoch"] == epoch), None) for j in runs]
            if all(p is not None for p in picked):
                cells[f"epoch {epoch}"] = picked
        base = np.array([[p["test_outcomes"] for p in cells["chosen on validation"]]])  # (1 seed, runs, rollouts)
        for name, picked in cells.items():
            rates = np.array([100 * p["test_success_rate"] for p in picked])
            d = paired_bootstrap(np.array([[p["test_outcomes"] for p in picked]]), base)
            paired = "-" if name.startswith("chosen") else f"{d.mean:+.1f} [{d.low:+.1f}, {d.high:+.1f}]"
            print(f"| {method} | {name} | {' / '.join(f'{x:.0f}' for x in rates)} | {rates.mean():.1f} "
                  f"| {rates.std(ddof=1):.1f} | {paired} |")


if __name__ == "__main__":
    main()
