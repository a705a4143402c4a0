"""What the intervener puts in the training data: interaction datasets side by side.

    .venv/bin/python benchmarks/table2/intervention_data.py A.hdf5 B.hdf5 ... [--names expert,keyboard]

For each interaction dataset (collected with ``"intervene": true``): episodes and their success,
the episodes a takeover rescued (success after an intervention), intervention steps, and the
actions on intervention steps beside the robot's own: mean |a| per translation axis, the share of
intervention steps whose translation is all zero (a key released or none pressed), and how many
distinct translation actions the takeover used (a keyboard gives few; a controller's output many).
This is what Sirius and IWR give half of every batch to.
"""

from __future__ import annotations

import argparse

import numpy as np

from olaf.data.hdf5 import iter_episodes
from olaf.data.interactions import INTV_LABELS_KEY, IntvLabel


def stats(path: str) -> dict[str, float]:
    episodes = successes = intervened = rescued = 0
    intervention, robot = [], []
    for _, episode in iter_episodes(path):
        if INTV_LABELS_KEY not in episode.extras:
            raise SystemExit(f"{path}: an episode without {INTV_LABELS_KEY}: not an interaction dataset")
        labels = episode.extras[INTV_LABELS_KEY]
        took_over = labels == int(IntvLabel.INTERVENTION)
        episodes += 1
        success = bool(episode.attrs.get("success"))
        successes += success
        if took_over.any():
            intervened += 1
            rescued += success
        intervention.append(episode.actions[took_over])
        robot.append(episode.actions[labels == int(IntvLabel.ROBOT)])
    a_intv, a_robot = np.concatenate(intervention), np.concatenate(robot)
    if not len(a_intv):
        raise SystemExit(f"{path}: no intervention steps (collected without takeover?)")
    moves = np.round(a_intv[:, :3], 3)
    return {"episodes": episodes, "success %": 100 * successes / episodes,
            "with takeover": intervened, "rescued %": 100 * rescued / max(intervened, 1),
            "takeover steps": len(a_intv),
            **{f"|a_{ax}| takeover": float(np.abs(a_intv[:, i]).mean()) for i, ax in enumerate("xyz")},
            **{f"|a_{ax}| robot": float(np.abs(a_robot[:, i]).mean()) for i, ax in enumerate("xyz")},
            "zero move %": 100 * float(np.mean(np.all(moves == 0, axis=1))),
            "distinct moves": len(np.unique(moves, axis=0))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("datasets", nargs="+")
    parser.add_argument("--names", help="comma-separated column names (default: the paths)")
    args = parser.parse_args()
    names = args.names.split(",") if args.names else args.datasets
    if len(names) != len(args.datasets):
        parser.error(f"--names gives {len(names)} names for {len(args.datasets)} datasets")
    rows = [stats(path) for path in args.datasets]
    print("| | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for key in rows[0]:
        cells = [f"{r[key]:.3f}" if isinstance(r[key], float) and r[key] < 1 else
                 f"{r[key]:.1f}" if isinstance(r[key], float) else str(r[key]) for r in rows]
        print(f"| {key} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
