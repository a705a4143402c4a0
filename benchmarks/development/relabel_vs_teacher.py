"""How much of the teacher's action each relabeling carries, on the same window steps.

    .venv/bin/python benchmarks/development/relabel_vs_teacher.py RUN_FOLDER --task can --seed 93

In a finished experiment folder with a ``teacher`` relabeling (the reference expert's action on
each window step), for every other relabeling of the same interactions: over the steps both
relabeled, the mean translation distance to the teacher's action before (the policy's) and after
the relabel, the share of that distance the relabel removes, and the cosine between the relabel's
change and the change the teacher would make (1: the same direction); the same distance for the
rotation (axes 3-5: the teacher's mean |rotation| beside it, before and after) and the mean |yaw|
(axis 5) of the teacher's and of the policy's action; and the share of
those steps whose gripper command (open or closed) is the teacher's, before and after, and the
share where the teacher closes and the relabel leaves the gripper open. Reads the folder only.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from olaf.data.hdf5 import iter_episodes


def load(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    return {name: (e.actions, e.extras["relabel_original_actions"], e.extras["relabel_status"])
            for name, e in iter_episodes(path)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--task", default="can")
    parser.add_argument("--seed", type=int, default=93)
    args = parser.parse_args()
    here = args.folder / args.task / f"seed{args.seed}"
    teachers = sorted(here.glob("*__relabel_*_teacher*.hdf5"))
    if not teachers:
        raise SystemExit(f"{here}: no teacher relabeling")
    teacher = load(teachers[0])
    print("| relabeling | steps | distance before | after | removed | cosine with the teacher's change "
          "| teacher's rotation | rotation distance before | after | teacher's yaw | policy's yaw "
          "| gripper as the teacher's: before | after | teacher closes, relabel open |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for path in sorted(here.glob("*__relabel_*.hdf5")):
        if path == teachers[0]:
            continue
        mine = load(path)
        before, after, cosines, grip_before, grip_after, missed = [], [], [], [], [], []
        turn, turn_before, turn_after, yaw, own_yaw = [], [], [], [], []
        for name, (actions, original, status) in mine.items():
            wanted, _, t_status = teacher[name]
            both = (status == 1) & (t_status == 1)
            a, o, w = actions[both, :3], original[both, :3], wanted[both, :3]
            grip_before += list((original[both, 6] > 0) == (wanted[both, 6] > 0))
            grip_after += list((actions[both, 6] > 0) == (wanted[both, 6] > 0))
            missed += list((wanted[both, 6] > 0) & (actions[both, 6] <= 0))
            turn += list(np.linalg.norm(wanted[both, 3:6], axis=1))
            yaw += list(np.abs(wanted[both, 5]))
            own_yaw += list(np.abs(original[both, 5]))
            turn_before += list(np.linalg.norm(original[both, 3:6] - wanted[both, 3:6], axis=1))
            turn_after += list(np.linalg.norm(actions[both, 3:6] - wanted[both, 3:6], axis=1))
            before += list(np.linalg.norm(o - w, axis=1))
            after += list(np.linalg.norm(a - w, axis=1))
            change, need = a - o, w - o
            norms = np.linalg.norm(change, axis=1) * np.linalg.norm(need, axis=1)
            ok = norms > 1e-9
            cosines += list((change[ok] * need[ok]).sum(1) / norms[ok])
        b, a = np.mean(before), np.mean(after)
        key = path.name.split("__relabel_")[1].removesuffix(".hdf5")
        print(f"| {key} | {len(before)} | {b:.2f} | {a:.2f} | {(b - a) / b:.0%} | {np.mean(cosines):+.2f} "
              f"| {np.mean(turn):.2f} | {np.mean(turn_before):.2f} | {np.mean(turn_after):.2f} "
              f"| {np.mean(yaw):.2f} | {np.mean(own_yaw):.2f} "
              f"| {np.mean(grip_before):.0%} | {np.mean(grip_after):.0%} | {np.mean(missed):.0%} |")


if __name__ == "__main__":
    main()
