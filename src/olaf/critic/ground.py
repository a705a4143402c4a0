"""The grounded relabel rule: one correction becomes a full action for each window step, computed
from that step's own textualized state (beyond the paper's one 0.2 nudge on one axis).

The critic's reading gives the intent (a direction, a turn, a thing to go to, a gripper command);
this module grounds it in each step's :class:`~olaf.critic.scene.Scene` *rebuilt from the state
text alone* (:func:`olaf.critic.scene.text_only_scene`: positions, angles and the gripper's
opening as the critic's prompt shows them; the stage and whether the robot holds the object are
guessed from those numbers). It never reads the teacher, the plan expert, the task's stage
machine or any simulator state the text does not carry.

- A direction ("left") is a displacement goal from where the person stopped the robot (the
  window's last step): ``DISPLACEMENT_CM`` along the named axis, or, if the stage's object lies that
  way nearer than that, its coordinate on the axis. Each step servos toward the goal on the named
  axis (never against the named sense); the axes the correction does not name follow ``other``:
  ``hold`` (servo back to where the window began, its first step: the drift that made the mistake
  is undone), ``original`` (the policy's own action), ``zero``, or ``object`` (those axes of the
  servo toward the stage's object, as "toward" below computes it).
- "Toward X" servos toward X's position in the text: sideways first while X is more than
  ``SIDEWAYS_CM`` to the side (at the height the step is at), then straight down or up, aiming a
  hover height above X where the guessed stage is to get above it; holding in a lifting stage, up.
  No motion named ("don't close yet") is "toward the stage's object".
- A turn: the yaw toward the named (or stage's) object's angle, at the demos' yaw speed;
  clockwise / counterclockwise at that speed.
- The yaw where the words name no turn: ``yaw`` decides: ``keep`` the policy's own, or ``object``:
  toward the stage object's angle in the text (modulo a half turn, the parallel gripper's symmetry)
  while the text shows the robot not holding it, at the demos' yaw profile (``YAW_FULL_DEG``). With
  ``object``, words that ask for a turn toward an object ("rotate to match the handle") also get
  that profile in place of ``YAW_SPEED``, holding or not (the words name the turn);
  clockwise / counterclockwise keep ``YAW_SPEED``. Where the text gives the object no angle (Can),
  the policy's yaw stays.
- The gripper: the intent's command. Where the words name none ("keep"), ``gripper`` decides:
  ``keep`` the policy's own command, or ``scene``: closed where the text shows the robot holding
  the object or at it (within ``GRASP_XY_CM`` sideways and ``GRASP_ABOVE_CM`` above its position,
  where the scripted demos of every task close), open elsewhere; ``aligned``: the same, but at the
  object only once turned onto its angle in the text within ``GRASP_ALIGNED_DEG`` (where the text
  gives it one; Can's does not, so there it is ``scene``).

Speeds are the demos' (``SPEED``: the median dominant-axis |action| of Can's scripted demos,
``YAW_SPEED`` the median |yaw action| where the demos turn); within ``SLOW_CM`` of a goal the command
shrinks linearly.
"""

from __future__ import annotations

import numpy as np

from olaf.critic.intent import DIRECTIONS, SIDEWAYS_CM, Intent, yaw_error
from olaf.critic.proposals import gripper_value
from olaf.critic.scene import HOVER_CM, Scene

SPEED = 0.79  # median dominant-axis |action| over Can's scripted demo steps (benchmarks/development/demo_speed.py)
YAW_SPEED = 0.25  # median |yaw action| over the demo steps that turn (the same script)
SLOW_CM = 3.0  # a goal nearer than this: the command shrinks linearly to 0
DISPLACEMENT_CM = 5.0  # how far a direction asks to go from where the window began, with no object that way
OTHER_AXES = ("hold", "original", "zero", "object")
YAW_RULES = ("keep", "object")
# The demos' yaw action against the yaw error the state text shows (the stage object's angle minus the
# gripper's, modulo 180 degrees, not holding): median +0.13 at 2-5 degrees, +0.35 at 5-10, +0.74 at 10-20,
# +1.00 beyond 20 (Square, development seed 94's 80 demos, 4106 steps; benchmarks/development/demo_speed.py
# --task square, 2026-12-20): full speed from this error, proportional below it
YAW_FULL_DEG = 20.0
# Where Can's scripted demos first close, over the stage's object in the state text (20 demos, development
# seed 93; benchmarks/development/demo_speed.py --task can): sideways 0.9 / 1.4 / 3.2 cm (10th / 50th / 90th
# percentile), 0 to 3 cm above it. On that seed's window steps the scene gripper agrees with the teacher's
# on 85% at 1.0 and 1.5 cm, 83% at 2 and 77% at 3.2 (the policy's own gripper: 66%). One threshold serves
# every task: the other tasks' demos first close at a median of 1.4 cm sideways (Square, 80 demos), 1.0
# (Threading, 15) and 1.0 (Coffee, 20), 0 to 1 cm above the object (demo_speed.py --task, 2026-12-20)
GRASP_XY_CM = 1.5
GRASP_ABOVE_CM = 3.0
# Gripper "aligned": at the object, close only once the text's yaw error to its angle is at most this. The
# scripted demos first close with |yaw error| 0 / 2 / 3 degrees (10th / 50th / 90th percentile; Threading,
# development seed 97's 15 demos) and 0 / 1 / 3 (Square, seed 94's demo seeds, 80 demos) (demo_speed.py
# --task, 2026-12-22). On Threading seed 97's window steps the scene gripper agrees with the plan's on 85%
# with no gate, 87% at 5 degrees, 88% at 3 and 90% at 2 (the policy's own gripper: 82%): the scene
# gripper closes at the needle while the plan still turns onto it (relabel_vs_teacher.py --gripper-zone).
# 2 is that table's best and the demos' median: it holds the gripper open in some states where the demos
# close (their 90th percentile is 3), and it rests on one development seed (90% against 88% at 3). Trained,
# it did worse than "scene" on that seed (55% against 68%, one run each; threading_gripper_97): not chosen
GRASP_ALIGNED_DEG = 2.0
# each gripper rule's yaw gate at the object (None: no gate); "keep" keeps the policy's command
GRIPPER_GATES = {"scene": None, "aligned": GRASP_ALIGNED_DEG}
GRIPPER_RULES = ("keep", *GRIPPER_GATES)
AXES = {"x": 0, "y": 1, "z": 2}


def _servo(error_cm: np.ndarray) -> np.ndarray:
    """A command toward ``error_cm`` (a vector in cm) at the demos' speed, slowing near the goal."""
    norm = float(np.linalg.norm(error_cm))
    if norm < 1e-9:
        return np.zeros_like(error_cm, dtype=np.float64)
    return SPEED * error_cm / norm * min(1.0, norm / SLOW_CM)


def _goal_of(scene: Scene, name: str | None) -> tuple[str | None, np.ndarray | None]:
    key = scene.landmark(name) or scene.landmark(scene.stage_target)
    if key is None:
        return None, None
    goal = scene.landmarks[key].astype(np.float64).copy()
    if scene.stage_purpose.lower().startswith("get above") and key == scene.landmark(scene.stage_target):
        goal[2] += HOVER_CM
    return key, goal


def _toward(scene: Scene, name: str | None) -> np.ndarray | None:
    """The translation toward the named object (the stage's where none is named)."""
    if scene.holding and scene.stage_purpose.lower().startswith("lift"):
        return np.array([0.0, 0.0, SPEED])
    key, goal = _goal_of(scene, name)
    if goal is None:
        return None
    delta = goal - scene.robot_pos
    if float(np.linalg.norm(delta[:2])) > SIDEWAYS_CM:
        out = np.zeros(3)
        out[:2] = _servo(delta[:2])
        return out
    return _servo(delta)


def stage_offset(scene: Scene) -> np.ndarray | None:
    """The stage's object's position in the text minus the gripper's, in cm (None: no such object)."""
    key = scene.landmark(scene.stage_target)
    if key is None:
        return None
    return scene.landmarks[key].astype(np.float64) - scene.robot_pos.astype(np.float64)


def at_object(scene: Scene, *, above_cm: float = GRASP_ABOVE_CM, aligned_deg: float | None = None) -> bool:
    """Whether the text shows the gripper where the demos close on the stage's object: within
    ``GRASP_XY_CM`` sideways and ``above_cm`` above it and, with ``aligned_deg``, turned onto its
    angle within that many degrees where the text gives it one (:func:`~olaf.critic.intent.yaw_error`)."""
    offset = stage_offset(scene)
    if offset is None or not (float(np.linalg.norm(offset[:2])) < GRASP_XY_CM and -above_cm <= offset[2] <= 0.5):
        return False
    if aligned_deg is None:
        return True
    error = yaw_error(scene)
    return error is None or abs(error) <= aligned_deg


def scene_gripper(scene: Scene, *, above_cm: float = GRASP_ABOVE_CM, aligned_deg: float | None = None) -> float:
    """The gripper the text asks for when the words name none: closed holding or at the object
    (:func:`at_object`, with its zone's height and yaw gate)."""
    return 1.0 if scene.holding or at_object(scene, above_cm=above_cm, aligned_deg=aligned_deg) else -1.0


def _yaw_profile(error_deg: float) -> float:
    """The demos' yaw command for a yaw error (degrees, :func:`~olaf.critic.intent.yaw_error`)."""
    return float(np.clip(error_deg / YAW_FULL_DEG, -1.0, 1.0))


def grounded_action(intent: Intent, scene: Scene, anchor: Scene, original: np.ndarray,
                    other: str = "hold", end: Scene | None = None, gripper: str = "keep",
                    yaw: str = "keep") -> np.ndarray | None:
    """The relabeled 7-D action for a window step whose text scene is ``scene`` (``anchor``: the
    window's first step's, ``end`` its last step's; None: ``scene``), or None where the text gives
    nothing to ground the intent in (no such object, no angle to turn toward)."""
    if other not in OTHER_AXES:
        raise ValueError(f"other must be one of {OTHER_AXES}, got {other!r}")
    if gripper not in GRIPPER_RULES:
        raise ValueError(f"gripper must be one of {GRIPPER_RULES}, got {gripper!r}")
    if yaw not in YAW_RULES:
        raise ValueError(f"yaw must be one of {YAW_RULES}, got {yaw!r}")
    original = np.asarray(original, dtype=np.float64)
    action = original.copy()
    if intent.gripper == "keep" and gripper != "keep":
        action[6] = scene_gripper(scene, aligned_deg=GRIPPER_GATES[gripper])
    else:
        action[6] = gripper_value(intent.gripper, original)
    here, start = scene.robot_pos.astype(np.float64), anchor.robot_pos.astype(np.float64)

    def others(named: set[int]) -> None:
        toward = _toward(scene, None) if other == "object" else None
        for k in set(range(3)) - named:
            if other == "zero":
                action[k] = 0.0
            elif other == "hold":
                action[k] = _servo(np.array([start[k] - here[k]]))[0]
            elif other == "object":
                action[k] = 0.0 if toward is None else toward[k]

    turned = False  # whether the words name the turn (then the object yaw does not replace it)
    if intent.motion in DIRECTIONS:
        axis, sign = DIRECTIONS[intent.motion]
        if axis == "yaw":
            action[5] = sign * YAW_SPEED
            others(set())
            turned = True
        else:
            i = AXES[axis]
            stop = end or scene
            origin = stop.robot_pos.astype(np.float64)
            reach = DISPLACEMENT_CM
            _, goal = _goal_of(stop, None)
            if goal is not None:
                along = sign * (goal[i] - origin[i])
                if 0.5 < along < DISPLACEMENT_CM:  # the stage's object lies that way, nearer: stop at it
                    reach = along
            target = origin[i] + sign * reach
            action[i] = sign * max(0.0, sign * _servo(np.array([target - here[i]]))[0])
            others({i})
    elif intent.motion == "rotate":
        error = yaw_error(scene, intent.target)
        if error is None:
            return None
        action[5] = _yaw_profile(error) if yaw == "object" else (1 if error >= 0 else -1) * YAW_SPEED
        others(set())
        turned = True
    else:  # toward an object, or no motion named: on with the stage
        move = _toward(scene, intent.target)
        if move is None:
            return None
        action[:3] = move
    if yaw == "object" and not turned and not scene.holding:
        error = yaw_error(scene)
        if error is not None:
            action[5] = _yaw_profile(error)
    return np.clip(action, -1.0, 1.0)
