"""How much a cell's test success depends on its training seed, per training recipe.

    .venv/bin/python benchmarks/development/recipe_spread.py FOLDER [FOLDER ...] [--write]
        [--base-folder F --base-method M]

FOLDER is an experiment folder (or its archive) whose cells ran several training runs on the same
data (``retrain.train_runs`` > 1), each scored on the same test rollouts. Prints, per task and
method: the recipe, each run's test success, mean, std over runs with its 95% chi-square interval
(five runs' std is itself uncertain: [0.60, 2.87] x std) and range; the rollout floor
sqrt(p (1 - p) / n) (the spread the test rollouts alone would give at the cell's mean rate p); the
bound a stable recipe must meet, max(5, 1.5 x floor); and what the training seed adds above the
floor, sqrt(max(0, std^2 - floor^2)). Then, per retrained policy and recipe, the std pooled over
every cell of the FOLDERs it trained (variances weighted by degrees of freedom, with its chi-square
interval on the pooled degrees of freedom) beside the pooled rollout floor and the mean bound: one
cell's five runs show a std below the bound only under bound / 2.87, the pool narrows that. The
paired differences are the first FOLDER's. ``--write`` writes FOLDER/spread.json:
``[{"task", "seed", "method", "recipe", "recipe_name", "policy", "test_rollouts", "test_success": [0-100 per
run]}]`` (``"recipe"`` names the recipe alone: cells of either policy can be ``"default"``),
with the shipped default called ``"default"``: the retrained policy's default recipe
(``olaf.policies.recipe.default_recipe``) at ``DEFAULT_CHECKPOINT``, with the epochs and learning rate
it gives that policy. That is the weight average's last checkpoint since 2026-12-20 (the task's
schedule for the mlp; for the transformer since 2026-12-22 twice its epochs at three times its
preset's learning rate, ``ema-long``); the archives made before 2026-12-20 name the plain recipe with
validation choice ``"plain"``. A recipe's name shows the epochs and the learning rate where they are
not the task's and the preset's.
"""

from __future__ import annotations

import argparse
import functools
from dataclasses import asdict
from pathlib import Path

import numpy as np

from olaf.experiments.config import ExperimentConfig
from olaf.experiments.report import collect_results, open_report
from olaf.files import write_json
from olaf.policies import POLICY_CONFIGS
from olaf.policies.recipe import DEFAULT_CHECKPOINT
from olaf.retrain import retrain_config
from olaf.stats import chi2_std_interval, paired_bootstrap, pooled_std, std_interval


@functools.cache
def _report(folder: Path) -> tuple[ExperimentConfig, dict]:
    """A folder's config and results, read once however many tables ask for them."""
    config, layout = open_report(folder)
    return config, collect_results(config, layout)


def spread_rows(folder: Path) -> list[dict]:
    config, results = _report(folder)
    if config.retrain.train_runs < 2:
        raise SystemExit(f"{folder}: one training run per cell (retrain.train_runs {config.retrain.train_runs})")
    rows = []
    for task in config.tasks:
        for method in config.methods:
            select = config.selection(method)  # the checkpoint rule and the schedule are part of a recipe's result
            trained = config.train_config(task, ["demos"], 0, method=method)  # the schedule and policy it ran with
            recipe = config.recipe_of(task, method)
            usual = retrain_config(task, ["demos"])  # the task's own schedule
            schedule = (trained.epochs, trained.steps_per_epoch) != (usual.epochs, usual.steps_per_epoch)
            changed = f", {trained.epochs} epochs" if schedule else ""
            lr = trained.policy_config().lr
            if lr != POLICY_CONFIGS.load(trained.policy).preset(trained.preset).lr:
                changed += f", Adam {lr:g}"
            name = f"{recipe}{changed}" if select == "validation" else f"{recipe}{changed}, {select} checkpoint"
            # the policy's default recipe on the config's pretraining: its schedule
            shipped = retrain_config(task, ["demos"], policy=trained.policy, pretrain=config.pretrain)
            default = select == DEFAULT_CHECKPOINT and _schedule(trained) == _schedule(shipped)
            for cell in (c for c in results["cells"] if c["task"] == task and c["method"] == method.name):
                runs = cell.get("train_runs") or []
                if len(runs) != config.retrain.train_runs:
                    continue  # not finished
                rows.append({"task": task, "seed": cell["seed"], "method": method.name,
                             "recipe": "default" if default else name,
                             "recipe_name": name, "policy": trained.policy,
                             "test_rollouts": len(runs[0]["test_outcomes"]),
                             "test_success": [round(100 * r["test_success_rate"], 2) for r in runs]})
    return rows


def _schedule(config) -> tuple:
    """What a recipe fixes of a run: its policy, steps, learning rate and optimizer settings."""
    return (config.policy, asdict(config.policy_config()), config.epochs, config.steps_per_epoch, config.ema_decay,
            config.lr_schedule, config.warmup_steps, config.grad_clip)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", type=Path, nargs="+", metavar="FOLDER")
    parser.add_argument("--write", action="store_true", help="write each FOLDER/spread.json")
    parser.add_argument("--base-folder", type=Path, help="the folder of the cell the others are paired against "
                        "(default: the first FOLDER; the same pipeline seed and test rollouts)")
    parser.add_argument("--base-method", help="that cell's method (default: the first)")
    args = parser.parse_args()
    rows_of = {folder: spread_rows(folder) for folder in args.folders}
    rows = [row for folder_rows in rows_of.values() for row in folder_rows]
    print("| task | seed | method | recipe | test success per run (%) | mean | std [95%] | range | floor | bound | "
          "training seed adds |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        values = np.array(row["test_success"])
        mean, std = values.mean(), values.std(ddof=1)
        floor = _floor(mean, row["test_rollouts"])
        bound = _bound(floor)
        adds = np.sqrt(max(0.0, std ** 2 - floor ** 2))
        per_run = " / ".join(f"{v:.0f}" for v in values)
        low, high = std_interval(values)
        print(f"| {row['task']} | {row['seed']} | {row['method']} | {row['recipe_name']} | {per_run} | {mean:.1f} "
              f"| {std:.1f} [{low:.1f}, {high:.1f}] | {values.min():.0f}-{values.max():.0f} | {floor:.1f} "
              f"| {bound:.1f}{' (met)' if std <= bound else ''} | {adds:.1f} |")
    pooled: dict[tuple[str, str], list[dict]] = {}
    for row in rows:  # the default's cells pool under one name, however their configs named it
        name = "default" if row["recipe"] == "default" else row["recipe_name"]
        pooled.setdefault((row["policy"], name), []).append(row)
    print("\n| policy | recipe | cells | pooled std [95%] | degrees of freedom | pooled floor | mean bound |"
          "\n|---|---|---|---|---|---|---|")
    for (policy, name), cells in pooled.items():
        std, df = pooled_std([np.array(c["test_success"]) for c in cells])
        low, high = chi2_std_interval(std, df)
        floors = [_floor(np.mean(c["test_success"]), c["test_rollouts"]) for c in cells]
        floor = float(np.sqrt(np.mean(np.square(floors))))
        bound = float(np.mean([_bound(f) for f in floors]))
        print(f"| {policy} | {name} | {len(cells)} | {std:.1f} [{low:.1f}, {high:.1f}] | {df} | {floor:.1f} "
              f"| {bound:.1f} |")
    folder = args.folders[0]
    base_folder = args.base_folder or folder
    base = _cells(base_folder)
    first = next(iter(base))
    base_key = first if args.base_method is None else (first[0], args.base_method)
    if base_key not in base:
        raise SystemExit(f"{base_folder} has no cell {base_key[1]!r}")
    print(f"\nMinus {base_key[1]} ({base_folder}), paired by test rollout (each rollout's success averaged "
          "over the runs; bootstrap 95% over rollouts):\n\n| method | difference (points) |\n|---|---|")
    for key, cell in _cells(folder).items():
        if key == base_key and base_folder == folder:
            continue
        other = base[(key[0], base_key[1])]
        if cell["test_seed"] != other["test_seed"] or len(cell["test_outcomes"]) != len(other["test_outcomes"]):
            raise SystemExit(f"{key[1]} and {base_key[1]} were not scored on the same test rollouts")
        d = paired_bootstrap(np.array([cell["test_outcomes"]]), np.array([other["test_outcomes"]]))
        print(f"| {key[1]} | {d.mean:+.1f} [{d.low:+.1f}, {d.high:+.1f}] |")
    if args.write:
        for out, folder_rows in rows_of.items():
            write_json(out / "spread.json", folder_rows)
            print(f"\nwrote {out / 'spread.json'}")


def _floor(mean: float, rollouts: int) -> float:
    """The spread (points) that ``rollouts`` test rollouts alone give at a success rate of ``mean`` %."""
    p = mean / 100
    return float(100 * np.sqrt(p * (1 - p) / rollouts))


def _bound(floor: float) -> float:
    """The spread a stable recipe must stay within at a rollout floor of ``floor`` points."""
    return max(5.0, 1.5 * floor)


def _cells(folder: Path) -> dict[tuple[tuple[str, int], str], dict]:
    """((task, seed), method) -> the cell's results, in the config's order."""
    config, results = _report(folder)
    return {((c["task"], c["seed"]), c["method"]): c
            for m in config.methods for c in results["cells"] if c["method"] == m.name}


if __name__ == "__main__":
    main()
