"""Two embedded-critic heads files on the hand-written held-out sets, paired by sentence.

    .venv/bin/python benchmarks/reader/heads_paired.py OLD.npz NEW.npz

For each set (v3, v2, v1) and field (gripper, motion, both): each file's accuracy, the difference
with a 95% bootstrap interval over sentences (10000 resamples), and the discordant counts (old
right and new wrong, and the reverse) with McNemar's exact two-sided p.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from critic_accuracy import HELDOUT, heldout_right

from olaf.critic.embedded import EmbeddedReader
from olaf.critic.scene import Scene
from olaf.stats import mcnemar_exact


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    args = parser.parse_args()
    scene = Scene(robot_pos=np.zeros(3), robot_yaw=0.0)
    readers = [EmbeddedReader(args.old), EmbeddedReader(args.new)]
    rng = np.random.default_rng(0)
    print(f"| set | field | {args.old.name} | {args.new.name} | new - old [95% CI] | old only / new only right | p |")
    print("|---|---|---|---|---|---|---|")
    for name in ("v3", "v2", "v1"):
        rows = json.loads((HELDOUT / f"heldout_{name}.json").read_text())
        right = [heldout_right(reader, rows, scene) for reader in readers]
        for field in ("gripper", "motion", "both"):
            old, new = right[0][field], right[1][field]
            diff = new.astype(float) - old.astype(float)
            boots = diff[rng.integers(0, len(diff), (10000, len(diff)))].mean(1)
            lo, hi = np.percentile(boots, [2.5, 97.5])
            b, c = int((old & ~new).sum()), int((~old & new).sum())
            print(f"| {name} ({len(rows)}) | {field} | {old.mean():.1%} | {new.mean():.1%} | "
                  f"{100 * diff.mean():+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}] | {b} / {c} | "
                  f"{mcnemar_exact(old, new):.3f} |")


if __name__ == "__main__":
    main()
