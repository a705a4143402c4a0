"""How much of a cell's score is its training seed: retrain finished cells with other seeds.

    .venv/bin/python benchmarks/development/train_seed_noise.py RUNS_FOLDER --task can --seed 23 \\
        --methods sirius,iwr --train-seeds 1023,2023 [--out DIR]

For each named cell of an experiment folder (its slug, e.g. ``sirius``): the same data, weighting
scheme, epochs and validation rollouts as the cell's own training (its ``config.json``), only the
training seed changed; the checkpoint is chosen on the validation rollouts as the cell's was, and
scored on the cell's own test rollouts (the same seeds), so each new score pairs with the cell's.
Prints per method the cell's test rate and each retrained one's, and their spread. Runs resume
(``OUT/<method>/seed<s>/``); nothing in RUNS_FOLDER is written.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from olaf.evaluate import evaluate
from olaf.files import write_json
from olaf.train import TrainConfig, train


def retrain(cell_dir: Path, marker: dict, train_seed: int, out: Path) -> dict:
    done = out / "test.done.json"
    if done.exists():
        return json.loads(done.read_text())
    config = TrainConfig(**json.loads((cell_dir / "config.json").read_text()))
    metrics = train(replace(config, seed=train_seed), out / "train", resume=True, progress=True)
    chosen = out / "train" / f"epoch_{metrics['best_epoch']}.pt"
    test_n = len(marker["test_outcomes"])
    result = evaluate(chosen, marker["task"], n=test_n, seed=marker["test_seed"], progress=True)
    row = {"train_seed": train_seed, "selected_epoch": metrics["best_epoch"],
           "validation_success_rate": metrics["best_success_rate"], "test_success_rate": result.success_rate,
           "test_outcomes": [int(e["success"]) for e in result.episodes]}
    write_json(done, row)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--task", required=True)
    parser.add_argument("--seed", type=int, required=True, help="the pipeline seed of the cells")
    parser.add_argument("--methods", required=True, help="comma-separated cell slugs (e.g. sirius,iwr)")
    parser.add_argument("--train-seeds", required=True, help="comma-separated training seeds")
    parser.add_argument("--out", type=Path, default=Path("runs/train_seed_noise"))
    args = parser.parse_args()
    seeds = [int(s) for s in args.train_seeds.split(",")]
    rows = []
    for slug in args.methods.split(","):
        cell_dir = args.folder / args.task / f"seed{args.seed}" / slug
        marker_path = cell_dir.with_name(f"{slug}.done.json")
        if not marker_path.exists():
            raise SystemExit(f"{marker_path} is missing: not a finished cell")
        marker = json.loads(marker_path.read_text())
        if "test_outcomes" not in marker:
            raise SystemExit(f"{marker_path}: no test outcomes (the cell did not choose its checkpoint on validation)")
        rates = [100 * marker["test_success_rate"]]
        for s in seeds:
            out = args.out / args.task / f"seed{args.seed}" / slug / f"seed{s}"
            rates.append(100 * retrain(cell_dir, marker, s, out)["test_success_rate"])
        rows.append((marker["method"], rates))
    print(f"| {args.task} seed {args.seed} | training seed {args.seed} (the cell) | "
          + " | ".join(f"training seed {s}" for s in seeds) + " | mean ± std | range |")
    print("|---" * (len(seeds) + 4) + "|")
    for name, rates in rows:
        print(f"| {name} | " + " | ".join(f"{r:.0f}" for r in rates)
              + f" | {np.mean(rates):.1f} ± {np.std(rates):.1f} | {max(rates) - min(rates):.0f} |")


if __name__ == "__main__":
    main()
