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

With ``--yaw-by-stage``, instead: where the teacher turns in the windows, and whether the state
text says which way. For the window steps the teacher relabeled, each step's scene is rebuilt from
its state text alone (:func:`olaf.critic.scene.text_only_scene`, as the grounded rule sees it; the
states are replayed in the simulator) and grouped by the stage guessed from the text. Per group:
the steps, the mean |yaw| of the teacher's and of the policy's action, and how often the sign of
the teacher's yaw (where it turns by more than 0.05) matches the turn each text rule proposes:
``object angle`` (toward the stage object's angle in the text modulo a half turn, the grounded
rule's :func:`olaf.critic.intent.yaw_error`), ``object angle, quarter`` (modulo a quarter turn: a
square nut fits a peg four ways) and ``policy`` (the policy's own sign). A rule the text supports
agrees near 100%, an unrelated one near 50%.

    .venv/bin/python benchmarks/development/relabel_vs_teacher.py RUN_FOLDER --task square --seed 94 --yaw-by-stage

With ``--gripper-zone``, instead: where the teacher closes, against the grounded rule's scene
gripper (:func:`olaf.critic.ground.scene_gripper`). On the same replayed window steps, the
gripper height above the stage object in the text, where the teacher closes and where it is open
(percentiles), and how often the scene gripper's command is the teacher's with the zone's height
(``GRASP_ABOVE_CM``) and its yaw gate (``aligned_deg``: closing at the object only once turned onto
its angle in the text) set to each of a few values, the rule's grippers ``scene`` and ``aligned``
named, on all the steps and on those the text shows not holding, beside the policy's own gripper;
and the steps by whether the text shows
holding, whether the simulator holds (which the rule never reads) and the teacher's command, with
the gripper's opening in the text. Chooses nothing: it prints what each zone would give. With
``--hold task``, the scenes read holding from the task's own band of openings (the grounded
rule's ``hold`` setting, :func:`olaf.critic.scene.hold_band`).

    .venv/bin/python benchmarks/development/relabel_vs_teacher.py RUN_FOLDER --task threading --seed 97 --gripper-zone
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from olaf.critic.intent import wrap_degrees, yaw_error
from olaf.critic.scene import DEFAULT_HOLD, HOLD_RULES
from olaf.data.hdf5 import iter_episodes, open_dataset
from olaf.data.interactions import STATUS_KEY, RelabelStatus

TURNING = 0.05  # a teacher's |yaw action| above this counts as a turn


def load(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    return {name: (e.actions, e.extras["relabel_original_actions"], e.extras[STATUS_KEY])
            for name, e in iter_episodes(path)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--task", default="can")
    parser.add_argument("--seed", type=int, default=93)
    parser.add_argument("--yaw-by-stage", action="store_true",
                        help="where the teacher turns, by the stage the state text gives, and what predicts it")
    parser.add_argument("--gripper-zone", action="store_true",
                        help="where the teacher closes, against the scene gripper's zone at a few heights")
    parser.add_argument("--hold", default=DEFAULT_HOLD, choices=HOLD_RULES,
                        help="with --gripper-zone or --yaw-by-stage: which openings the text scenes read as holding")
    args = parser.parse_args()
    if args.hold != DEFAULT_HOLD and not (args.gripper_zone or args.yaw_by_stage):
        parser.error("--hold reads the text scenes of --gripper-zone or --yaw-by-stage")
    here = args.folder / args.task / f"seed{args.seed}"
    teachers = sorted(here.glob("*__relabel_*_teacher*.hdf5"))
    if not teachers:
        raise SystemExit(f"{here}: no teacher relabeling")
    if args.yaw_by_stage:
        yaw_by_stage(teachers[0], args.task, args.hold)
        return
    if args.gripper_zone:
        gripper_zone(teachers[0], args.task, args.hold)
        return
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
            both = (status == RelabelStatus.RELABELED) & (t_status == RelabelStatus.RELABELED)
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


def window_scenes(path: Path, task: str, hold: str):
    """Each teacher-relabeled window step of the relabeling at ``path``: (its scene rebuilt from the
    state text alone, as the grounded rule sees it, holding read by ``hold``; the teacher's action;
    the policy's action; whether the simulator holds the object (:meth:`TaskEnv.holding`, the
    episode replayed in order), which the rule never reads; the gripper's opening in the text)."""
    from olaf.critic.scene import parse_state_text, text_only_scene
    from olaf.data.hdf5 import env_args_of
    from olaf.envs import env_from_args

    with open_dataset(path) as f:
        env = env_from_args(env_args_of(f), str(path))
    try:
        for _, episode in iter_episodes(path):
            status = episode.extras[STATUS_KEY]
            policy = episode.extras["relabel_original_actions"]
            relabeled = set(np.flatnonzero(status == RelabelStatus.RELABELED).tolist())
            for i in range(max(relabeled) + 1 if relabeled else 0):
                env.replay_state(episode.states[i], i)  # in order: holding() reads the object's resting height
                if i not in relabeled:
                    continue
                text = env.state_text()
                opening = parse_state_text(text).get("Gripper Opening", [np.nan])[0]
                yield text_only_scene(task, text, hold), episode.actions[i], policy[i], bool(env.holding()), opening
    finally:
        env.close()


def gripper_zone(path: Path, task: str, hold: str) -> None:
    """The ``--gripper-zone`` tables of the teacher relabeling at ``path`` (the module's docstring)."""
    from olaf.critic.ground import GRASP_ABOVE_CM, GRASP_XY_CM, GRIPPER_GATES, scene_gripper, stage_offset

    # the zones compared: (height above the object, cm; the yaw left to turn onto its angle, degrees, or None)
    rules = {(GRASP_ABOVE_CM, gate): f"gripper {name}" for name, gate in GRIPPER_GATES.items()}
    zones = sorted({*rules, (2.0, None), (1.0, None), (0.5, None), (GRASP_ABOVE_CM, 5.0), (GRASP_ABOVE_CM, 3.0),
                    (1.0, 3.0)}, key=lambda z: (z[1] is not None, -z[0], -(z[1] or 0)))
    rows = list(window_scenes(path, task, hold))  # (scene, teacher's action, policy's, simulator holds, opening)
    scenes = [row[0] for row in rows]
    held = np.array([scene.holding for scene in scenes])
    wanted = np.array([row[1][6] > 0 for row in rows])
    own = np.array([row[2][6] > 0 for row in rows])
    print(f"{path.name}: {len(rows)} window steps the teacher relabeled; {held.sum()} the text shows holding")
    print("| not holding, within the zone's sideways reach | steps | height above the object, cm: 10th | 50th | 90th |")
    print("|---|---|---|---|---|")
    near = defaultdict(list)
    for scene, closed in zip(scenes, wanted):
        offset = stage_offset(scene)
        if not scene.holding and offset is not None and float(np.linalg.norm(offset[:2])) < GRASP_XY_CM:
            near[bool(closed)].append(-float(offset[2]))
    for label, closed in (("teacher closed", True), ("teacher open", False)):
        heights = near[closed]
        cells = " | ".join(f"{np.percentile(heights, q):+.1f}" for q in (10, 50, 90)) if heights else "- | - | -"
        print(f"| {label} | {len(heights)} | {cells} |")
    print()
    print("| zone: height, cm | yaw left, degrees | gripper as the teacher's: all | not holding "
          "| closes, teacher open |")
    print("|---|---|---|---|---|")
    for above, aligned in zones:
        closes = np.array([scene_gripper(scene, above_cm=above, aligned_deg=aligned) > 0 for scene in scenes])
        agree = closes == wanted
        rule = f" ({rules[above, aligned]})" if (above, aligned) in rules else ""
        print(f"| {above:.1f}{rule} | {'-' if aligned is None else f'{aligned:.0f}'} | {agree.mean():.0%} "
              f"| {agree[~held].mean():.0%} | {(closes & ~wanted).mean():.0%} |")
    print(f"| the policy's own gripper | | {(own == wanted).mean():.0%} | {(own == wanted)[~held].mean():.0%} "
          f"| {(own & ~wanted).mean():.0%} |")
    print()
    print("| the text shows holding | the simulator holds | teacher | steps | gripper opening in the text: 10th | 50th "
          "| 90th |")
    print("|---|---|---|---|---|---|---|")
    groups = defaultdict(list)
    for scene, teacher, _, holds, opening in rows:
        groups[(scene.holding, holds, "closed" if teacher[6] > 0 else "open")].append(opening)
    yes = {True: "yes", False: "no"}
    for (text_holds, holds, teacher), openings in sorted(groups.items(), reverse=True):
        cells = " | ".join(f"{np.percentile(openings, q):.0f}" for q in (10, 50, 90))
        print(f"| {yes[text_holds]} | {yes[holds]} | {teacher} | {len(openings)} | {cells} |")


def object_turn(scene, period: float) -> int | None:
    """The sense of the turn onto the stage object's angle modulo ``period`` degrees (180: the
    grounded rule's, :func:`olaf.critic.intent.yaw_error`)."""
    error = yaw_error(scene)
    if error is None:
        return None
    return 1 if wrap_degrees(error, period) >= 0 else -1


def yaw_by_stage(path: Path, task: str, hold: str) -> None:
    """The ``--yaw-by-stage`` table of the teacher relabeling at ``path`` (the module's docstring)."""
    rows: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for scene, teacher_action, policy_action, _, _ in window_scenes(path, task, hold):
        group = rows[f"{scene.stage}{' (holding)' if scene.holding else ''}"]
        teacher, own = float(teacher_action[5]), float(policy_action[5])
        group["teacher"].append(abs(teacher))
        group["policy"].append(abs(own))
        if abs(teacher) > TURNING:
            sense = 1 if teacher > 0 else -1
            for name, proposed in (("object angle", object_turn(scene, 180.0)),
                                   ("object angle, quarter", object_turn(scene, 90.0)),
                                   ("policy", (1 if own > 0 else -1) if abs(own) > 1e-6 else None)):
                if proposed is not None:
                    group["agrees: " + name].append(proposed == sense)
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
