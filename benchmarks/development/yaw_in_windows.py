"""Where the teacher turns in the windows OLAF relabels, and whether the state text says which way.

    .venv/bin/python benchmarks/development/yaw_in_windows.py RUN_FOLDER --task square --seed 94

In a finished experiment folder with a ``teacher`` relabeling (the reference expert's action on
each window step), for the window steps the teacher relabeled: each step's scene is rebuilt from
its state text alone (:func:`olaf.critic.scene.text_only_scene`, as the grounded rule sees it) and
grouped by the stage guessed from the text. Per group: the steps, the mean |yaw| of the teacher's
and of the policy's action, and how often the sign of the teacher's yaw (where it turns by more
than 0.05) matches the turn each text rule proposes:

- ``object angle``: toward the stage object's angle in the text, modulo a half turn (the parallel
  gripper's symmetry), as the grounded rule computes it (:func:`olaf.critic.intent.yaw_error`);
- ``object angle, quarter``: the same modulo a quarter turn (a square nut fits a peg four ways);
- ``policy``: the sign of the policy's own yaw.

A rule that the text supports agrees near 100%, an unrelated one near 50%. Reads the folder and
replays states in the simulator (no rollouts, no training).
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from olaf.critic.intent import wrap_degrees, yaw_error
from olaf.critic.scene import text_only_scene
from olaf.data.hdf5 import env_args_of, iter_episodes, open_dataset
from olaf.data.interactions import STATUS_KEY, RelabelStatus
from olaf.envs import env_from_args

TURNING = 0.05  # a teacher's |yaw action| above this counts as a turn


def object_turn(scene, period: float) -> int | None:
    """The sense of the turn onto the stage object's angle modulo ``period`` degrees (180: the
    grounded rule's, :func:`olaf.critic.intent.yaw_error`)."""
    error = yaw_error(scene)
    if error is None:
        return None
    return 1 if wrap_degrees(error, period) >= 0 else -1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--task", default="square")
    parser.add_argument("--seed", type=int, default=94)
    args = parser.parse_args()
    here = args.folder / args.task / f"seed{args.seed}"
    teachers = sorted(here.glob("*__relabel_*_teacher*.hdf5"))
    if not teachers:
        raise SystemExit(f"{here}: no teacher relabeling")
    path = teachers[0]
    with open_dataset(path) as f:
        env = env_from_args(env_args_of(f), str(path))
    rows: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    try:
        for _, episode in iter_episodes(path):
            status = episode.extras[STATUS_KEY]
            policy = episode.extras["relabel_original_actions"]
            for i in np.flatnonzero(status == RelabelStatus.RELABELED):
                env.set_state(episode.states[i])
                scene = text_only_scene(args.task, env.state_text())
                group = rows[f"{scene.stage}{' (holding)' if scene.holding else ''}"]
                teacher, own = float(episode.actions[i, 5]), float(policy[i, 5])
                group["teacher"].append(abs(teacher))
                group["policy"].append(abs(own))
                if abs(teacher) > TURNING:
                    sense = 1 if teacher > 0 else -1
                    for name, proposed in (("object angle", object_turn(scene, 180.0)),
                                           ("object angle, quarter", object_turn(scene, 90.0)),
                                           ("policy", (1 if own > 0 else -1) if abs(own) > 1e-6 else None)):
                        if proposed is not None:
                            group["agrees: " + name].append(proposed == sense)
    finally:
        env.close()
    rules = ("object angle", "object angle, quarter", "policy")
    print(f"{path.name}: window steps the teacher relabeled, by the stage guessed from the state text")
    print("| guessed stage | steps | teacher's mean abs yaw | policy's | turning steps | "
          + " | ".join(f"sign agrees: {r}" for r in rules) + " |")
    print("|---|---|---|---|---|" + "---|" * len(rules))
    for stage, group in sorted(rows.items(), key=lambda kv: -len(kv[1]["teacher"])):
        turning = sum(1 for v in group["teacher"] if v > TURNING)
        cells = [f"{100 * np.mean(group[k]):.0f}% of {len(group[k])}" if group[k] else "-"
                 for k in (f"agrees: {r}" for r in rules)]
        print(f"| {stage} | {len(group['teacher'])} | {np.mean(group['teacher']):.2f} | {np.mean(group['policy']):.2f}"
              f" | {turning} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
