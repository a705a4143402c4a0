"""What a correction asks for, in a small structured form, and how the scene turns it into a move.

A grounded critic does not ask a language model for spatial reasoning: it maps the correction to
an :class:`Intent` (gripper open / close / keep; a motion: a direction in the robot's frame, a turn,
toward a named object, or none), and :func:`resolve_motion` turns that into one of the
one-dimensional moves using the positions in the textualized state ("closer to the can" becomes
the axis along which the can is farthest, seen from the gripper).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from olaf.critic.scene import HOVER_CM, Scene

# The robot's frame: x forward (away from its base), y to its left, z up; yaw counterclockwise
# seen from above.
DIRECTIONS: dict[str, tuple[str, int]] = {
    "forward": ("x", 1),
    "backward": ("x", -1),
    "left": ("y", 1),
    "right": ("y", -1),
    "up": ("z", 1),
    "down": ("z", -1),
    "rotate_ccw": ("yaw", 1),
    "rotate_cw": ("yaw", -1),
}
MOTIONS = (*DIRECTIONS, "rotate", "toward", "none")  # rotate: a turn whose sense the scene decides
GRIPPERS = ("open", "close", "keep")
# The one-dimensional unit moves, in the paper's order (Action 0..7).
ONEDIM_MOVES: tuple[tuple[str, int], ...] = (("x", 1), ("y", 1), ("z", 1), ("yaw", 1),
                                            ("x", -1), ("y", -1), ("z", -1), ("yaw", -1))
AXIS_INDEX = {"x": 0, "y": 1, "z": 2, "roll": 3, "pitch": 4, "yaw": 5}


@dataclass(frozen=True)
class Intent:
    """``gripper`` one of GRIPPERS; ``motion`` one of MOTIONS; ``target`` the object a "toward"
    motion (or a turn) is about, as named in the scene, or None for the current stage's object."""

    gripper: str = "keep"
    motion: str = "none"
    target: str | None = None

    def __post_init__(self) -> None:
        if self.gripper not in GRIPPERS:
            raise ValueError(f"gripper must be one of {GRIPPERS}, got {self.gripper!r}")
        if self.motion not in MOTIONS:
            raise ValueError(f"motion must be one of {MOTIONS}, got {self.motion!r}")

    def to_dict(self) -> dict:
        return asdict(self)


def mentioned(text: str, scene: Scene) -> str | None:
    """The scene object the text names (the last one named: "leave the can, go to the bin")."""
    lowered = f" {text.lower()} "
    best, where = None, -1
    for noun in scene.nouns():
        for form in (noun, noun + "s"):
            at = lowered.rfind(f" {form}")
            if at > where and not lowered[at + 1 + len(form)].isalpha():
                best, where = noun, at
    return scene.landmark(best) if best else None


def wrap_degrees(angle: float, period: float = 360.0) -> float:
    return (angle + period / 2) % period - period / 2


SIDEWAYS_CM = 1.5  # farther than this to the side of an object: move sideways first


def toward(scene: Scene, name: str | None) -> tuple[str, int] | None:
    """The one-dimensional move that best brings the gripper toward the named object.

    A manipulation prior, read from the stage's purpose, not a plan: in a stage that is to lift
    what the robot holds, go up; to "get above" an object, aim ``HOVER_CM`` over it. Otherwise,
    while the object is more than ``SIDEWAYS_CM`` to the side, move sideways (along the larger
    offset); once over it, straight down or up to it."""
    key = scene.landmark(name) or scene.landmark(scene.stage_target)
    if key is None:
        return None
    purpose = scene.stage_purpose.lower()
    if scene.holding and purpose.startswith("lift"):
        return ("z", 1)
    goal = scene.landmarks[key].astype(np.float64).copy()
    if purpose.startswith("get above") and key == scene.landmark(scene.stage_target):
        goal[2] += HOVER_CM
    delta = goal - scene.robot_pos
    if float(np.linalg.norm(delta[:2])) > SIDEWAYS_CM:
        i = int(np.argmax(np.abs(delta[:2])))
        return ("xy"[i], 1 if delta[i] >= 0 else -1)
    return ("z", 1 if delta[2] >= 0 else -1)


def yaw_error(scene: Scene, name: str | None = None) -> float | None:
    """The turn (degrees, in [-90, 90)) that aligns the gripper with the named object (the stage's
    where none is named) in the scene: a parallel gripper is symmetric under half a turn; None
    when the scene gives no angle for it (no guessed default)."""
    key = scene.landmark(name) or scene.landmark(scene.stage_target)
    if key is None or key not in scene.yaws:
        return None
    return wrap_degrees(scene.yaws[key] - scene.robot_yaw, 180.0)


def turn(scene: Scene, name: str | None) -> tuple[str, int] | None:
    """The sense of yaw that aligns the gripper with the object (:func:`yaw_error`)."""
    diff = yaw_error(scene, name)
    return None if diff is None else ("yaw", 1 if diff >= 0 else -1)


def resolve_motion(intent: Intent, scene: Scene) -> tuple[str, int] | None:
    """The (axis, sign) move the intent asks for in this scene. A correction that names no motion
    ("don't grab yet") means: carry on with the stage, i.e. toward the stage's object."""
    if intent.motion in DIRECTIONS:
        return DIRECTIONS[intent.motion]
    if intent.motion == "rotate":
        return turn(scene, intent.target)
    return toward(scene, intent.target)


def move_index(move: tuple[str, int] | None) -> int | None:
    return None if move is None else ONEDIM_MOVES.index(move)


def intent_from_simulated(record: dict) -> Intent:
    """The privileged intent a simulated user stored with a stop, as an :class:`Intent`."""
    motion = record.get("motion")
    name = "none"
    if motion:
        name = next(k for k, v in DIRECTIONS.items() if v == (motion["axis"], int(motion["sign"])))
    return Intent(gripper=record.get("gripper") or "keep", motion=name, target=record.get("target"))
