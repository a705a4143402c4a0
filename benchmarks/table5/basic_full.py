"""Basic against Full relabeling of the same interactions: how much the labels differ, and what each cost.

    .venv/bin/python benchmarks/table5/basic_full.py RUNS_FOLDER [RUNS_FOLDER ...]

For every (task, seed) of an experiment folder that holds both a Basic relabeling (one critic
query per stop, the answer on all K steps) and a Full one (one query per step, each step's own
state) of one interaction dataset: the relabeled steps whose action differs between the two, per
action dimension, and, from the relabel stages' markers, the critic's queries, model calls (reads
its cache could not answer) and seconds per stop. The paper's Table V compares the two by
success only; this says what the two modes hand to training in the first place.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from olaf.data.hdf5 import iter_episodes
from olaf.data.interactions import STATUS_KEY, RelabelStatus

DIMS = ("x", "y", "z", "roll", "pitch", "yaw", "gripper")


def relabeled_actions(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per episode: the relabeled steps' mask and the actions."""
    out = {}
    for name, episode in iter_episodes(path):
        status = episode.extras.get(STATUS_KEY)
        if status is not None:
            out[name] = (status == int(RelabelStatus.RELABELED), episode.actions)
    return out


def compare(basic: Path, full: Path) -> dict[str, float]:
    a, b = relabeled_actions(basic), relabeled_actions(full)
    if set(a) != set(b):
        raise SystemExit(f"{basic} and {full} hold different episodes: not relabelings of one dataset")
    both = differ = 0
    per_dim = np.zeros(len(DIMS))
    for name, (mask_a, actions_a) in a.items():
        mask_b, actions_b = b[name]
        mask = mask_a & mask_b
        changed = np.abs(actions_a[mask] - actions_b[mask]) > 1e-6
        both += int(mask.sum())
        differ += int(changed.any(axis=1).sum())
        per_dim += changed.sum(axis=0)
    row = {"steps relabeled by both": both, "differ %": 100 * differ / max(both, 1)}
    row |= {f"{d} differs %": 100 * n / max(both, 1) for d, n in zip(DIMS, per_dim) if n}
    for mode, path in (("basic", basic), ("full", full)):
        marker = json.loads(path.with_name(path.name.removesuffix(".hdf5") + ".done.json").read_text())
        stops = max(int(marker["stops"]), 1)
        row[f"{mode} calls/stop"] = marker["critic_calls"] / stops
        row[f"{mode} s/stop"] = float(marker["seconds"]) / stops
    return row


def pairs(folder: Path) -> list[tuple[str, Path, Path]]:
    found = []
    for basic in sorted(folder.glob("*/seed*/*__relabel_*_basic_*.hdf5")):
        full = basic.with_name(basic.name.replace("_basic_", "_full_"))
        if full.exists():
            interactions = basic.name.split("__relabel_")[0]  # interact_long, interact_long_intv, ...
            found.append((f"{basic.parent.parent.name}/{basic.parent.name}/{interactions}", basic, full))
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", nargs="+", type=Path)
    args = parser.parse_args()
    rows = [(where, compare(basic, full)) for folder in args.folders for where, basic, full in pairs(folder)]
    if not rows:
        raise SystemExit("no folder holds a Basic and a Full relabeling of one interaction dataset")
    keys = list(dict.fromkeys(k for _, row in rows for k in row))
    print("| task/seed/interactions | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for where, row in rows:
        print(f"| {where} | " + " | ".join(f"{row[k]:.1f}" if isinstance(row.get(k), float) else str(row.get(k, 0))
                                          for k in keys) + " |")


if __name__ == "__main__":
    main()
