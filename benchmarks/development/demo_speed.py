"""The speed profile of the scripted demos, which the grounded relabel rule commands.

    .venv/bin/python benchmarks/development/demo_speed.py DEMOS.hdf5 [DEMOS.hdf5 ...]

Prints, over every demo step: the percentiles of the dominant translation component |a| (the
grounded rule's ``SPEED`` is its median on Can's demos, 0.79 on 2026-12-19, pipeline seed 93's
``pretrain/demos.hdf5``), the share of steps each axis dominates and its median, and the median
|yaw action| where the demos turn (``YAW_SPEED``, 0.25). With ``--task``, also where each demo first
closes the gripper, over the stage's object in the state text as the grounded rule sees it
(``text_only_scene``): its sideways distance and its height above the object's position, in cm
(``GRASP_XY_CM`` 1.5 and ``GRASP_ABOVE_CM`` 3 on Can: sideways median 1.4, height 0 to 3 from the
10th to the 90th percentile), and, where the text gives the object an angle, the yaw error left
to turn (:func:`olaf.critic.intent.yaw_error`) when they close; and the gripper's opening in the
state text where the demos grasp the object (robosuite's finger-pad contact check, read here to
measure the task's ``hold_opening``, which the grounded rule's ``hold: task`` then reads from the
text alone): its 1st and 99th percentiles, widened by ``HOLD_MARGIN`` on each side.
"""

from __future__ import annotations

import argparse

import numpy as np

from olaf.data.hdf5 import episode_names, open_dataset, read_episode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("demos", nargs="+")
    parser.add_argument("--task", default=None, help="also where the demos first close, from the state text")
    args = parser.parse_args()
    for path in args.demos:
        with open_dataset(path) as f:
            actions = np.concatenate([read_episode(f["data"][n]).actions for n in episode_names(f)])
        move = actions[:, :3]
        dominant = np.abs(move).max(1)
        moving = dominant > 0.05
        print(f"{path}: {len(actions)} steps, {moving.mean():.0%} moving")
        print("  dominant |a| percentiles 25/50/75/90:", np.percentile(dominant[moving], [25, 50, 75, 90]).round(2))
        for axis, name in enumerate("xyz"):
            rows = (np.abs(move).argmax(1) == axis) & moving
            median = np.median(np.abs(move[rows, axis]))
            print(f"  {name}: dominant on {rows.mean():.0%} of steps, median |a| {median:.2f}")
        turning = np.abs(actions[:, 5]) > 0.05
        print(f"  yaw: {turning.mean():.0%} of steps turn, median |a| {np.median(np.abs(actions[turning, 5])):.2f}")
        if args.task:
            from olaf.envs import make_env

            env = make_env(args.task)  # one simulator for the three passes over the demos
            try:
                first_close(env, path, args.task)
                yaw_profile(env, path, args.task)
                hold_opening(env, path)
            finally:
                env.close()


def text_scenes(env, path: str, task: str, steps_of):
    """(episode, step, scene) for each demo step ``steps_of(episode)`` picks, its scene rebuilt
    from the state text alone, as the grounded rule sees it."""
    from olaf.critic.scene import text_only_scene

    with open_dataset(path) as f:
        for name in episode_names(f):
            episode = read_episode(f["data"][name])
            for i in steps_of(episode):
                env.set_state(episode.states[i])
                yield episode, int(i), text_only_scene(task, env.state_text())


def _first_close(episode) -> np.ndarray:
    return np.flatnonzero(episode.actions[:, 6] > 0)[:1]


def first_close(env, path: str, task: str) -> None:
    from olaf.critic.ground import stage_offset
    from olaf.critic.intent import yaw_error

    sideways, above, turn = [], [], []
    for _, _, scene in text_scenes(env, path, task, _first_close):
        offset = stage_offset(scene)
        if offset is None:
            continue
        sideways.append(float(np.linalg.norm(offset[:2])))
        above.append(float(-offset[2]))
        error = yaw_error(scene)
        if error is not None:
            turn.append(abs(error))
    print(f"  first close ({len(sideways)} demos), over the stage's object in the state text, cm, "
          "percentiles 10/50/90:")
    print("    sideways", np.percentile(sideways, [10, 50, 90]).round(1),
          " above", np.percentile(above, [10, 50, 90]).round(1))
    if turn:
        print(f"    |yaw error| to the object's angle, degrees ({len(turn)} demos whose text gives it):",
              np.percentile(turn, [10, 50, 90]).round(1), " max", round(max(turn), 1))


YAW_BINS = (0, 2, 5, 10, 20, 40, 90)  # |yaw error| bins, degrees


def yaw_profile(env, path: str, task: str) -> None:
    """The demos' yaw action against the yaw error the state text shows: the stage object's angle
    minus the gripper's, modulo a half turn (the parallel gripper's symmetry), on the steps whose
    text scene gives the stage object an angle and shows the robot not holding it."""
    from olaf.critic.intent import yaw_error

    errors, yaws = [], []
    for episode, i, scene in text_scenes(env, path, task, lambda episode: range(len(episode.actions))):
        error = yaw_error(scene)
        if scene.holding or error is None:
            continue
        errors.append(error)
        yaws.append(float(episode.actions[i, 5]))
    if not errors:
        print("  yaw profile: no demo step's text gives the stage object an angle")
        return
    err, yaw = np.abs(np.array(errors)), np.array(yaws) * np.sign(errors)  # yaw > 0: turns toward the angle
    print(f"  yaw toward the stage object's angle ({len(err)} steps not holding, with an angle): "
          "|error| bin (deg) -> steps, median yaw action toward it")
    for lo, hi in zip(YAW_BINS, YAW_BINS[1:]):
        rows = (err >= lo) & (err < hi)
        if rows.any():
            print(f"    [{lo}, {hi}): {rows.sum()} steps, median {np.median(yaw[rows]):+.2f}")


HOLD_MARGIN = 3  # openings (x1000) added on each side of the demos' 1st-99th percentile


def hold_opening(env, path: str) -> None:
    """The gripper's opening in the state text (x1000) on the demo steps where robosuite's
    finger-pad contact check says the robot grasps the object, and the band ``hold: task`` reads as
    holding. Not :meth:`TaskEnv.holding`, whose "evidently carried" branch also counts Coffee's pod
    seated in its holder, off its resting height beside a shut gripper (openings 1-10)."""
    from olaf.critic.scene import parse_state_text

    held, free = [], []
    with open_dataset(path) as f:
        for name in episode_names(f):
            episode = read_episode(f["data"][name])
            for state in episode.states:
                env.set_state(state)
                opening = parse_state_text(env.state_text())["Gripper Opening"][0]
                (held if env.is_grasping(env.grasp_object) else free).append(opening)
    low, high = np.percentile(held, [1, 99])
    print(f"  gripper opening where the demos grasp the object ({len(held)} steps), 1/10/50/90/99 percentiles:",
          np.percentile(held, [1, 10, 50, 90, 99]).round(0), f"-> hold band ({int(round(low)) - HOLD_MARGIN}, "
          f"{int(round(high)) + HOLD_MARGIN}); where they do not ({len(free)} steps), 1/10/50:",
          np.percentile(free, [1, 10, 50]).round(0))


if __name__ == "__main__":
    main()
