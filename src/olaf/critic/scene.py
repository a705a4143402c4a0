"""What a critic knows about a state: the :class:`Scene`, parsed from the textualized state (or a task environment)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from olaf.envs.base import TaskEnv
from olaf.errors import OlafError


@dataclass
class Scene:
    """What a critic knows about the state, from the textualized state (centimetres, degrees):
    the gripper's position and yaw, the named positions (and yaws) in the scene, the task stage,
    the object that stage is about and what it is for, and whether the robot holds the object."""

    robot_pos: np.ndarray
    robot_yaw: float
    landmarks: dict[str, np.ndarray] = field(default_factory=dict)
    yaws: dict[str, float] = field(default_factory=dict)
    aliases: dict[str, str] = field(default_factory=dict)
    stage: str = ""
    stage_target: str | None = None
    stage_purpose: str = ""
    holding: bool = False

    def landmark(self, name: str | None) -> str | None:
        """The scene's name for an object mentioned as ``name`` (aliases and plural-insensitive)."""
        if not name:
            return None
        name = name.lower().strip()
        for candidate in (name, name.rstrip("s"), self.aliases.get(name), self.aliases.get(name.rstrip("s"))):
            if candidate and candidate in self.landmarks:
                return candidate
        return None

    def nouns(self) -> list[str]:
        """Every name an object can be called by, longest first (for matching in text)."""
        return sorted({*self.landmarks, *(a for a, t in self.aliases.items() if t in self.landmarks)},
                      key=lambda n: (-len(n), n))


_LINE = re.compile(r"^\s*(?P<name>[^:]+):\s*\[(?P<values>[^\]]*)\]\s*$")


def parse_state_text(text: str) -> dict[str, list[float]]:
    """``Name: [a b c]`` lines (the textualized state) back into named vectors."""
    out = {}
    for line in text.splitlines():
        match = _LINE.match(line)
        if match:
            out[match.group("name").strip()] = [float(v) for v in match.group("values").replace(",", " ").split()]
    return out


def scene_from_state(state: dict[str, list[float]], aliases: dict[str, str] | None = None, stage: str = "",
                     stage_target: str | None = None, holding: bool = False, stage_purpose: str = "") -> Scene:
    robot = state.get("Robot Position")
    angles = state.get("Robot Angles")
    if robot is None or len(robot) != 3:
        raise ValueError("the textualized state has no 'Robot Position: [x y z]' line")
    if angles is None or len(angles) != 3:  # no silent zeros: the yaw decides turns
        raise ValueError("the textualized state has no 'Robot Angles: [roll pitch yaw]' line")
    landmarks, yaws = {}, {}
    for name, values in state.items():
        lowered = name.lower()
        if lowered.endswith(" position") and lowered != "robot position" and len(values) == 3:
            landmarks[lowered[: -len(" position")]] = np.asarray(values, dtype=np.float64)
        elif lowered.endswith(" angles") and lowered != "robot angles" and len(values) == 3:
            yaws[lowered[: -len(" angles")]] = float(values[2])
    scene = Scene(robot_pos=np.asarray(robot, dtype=np.float64), robot_yaw=float(angles[2]), landmarks=landmarks,
                  yaws=yaws, aliases={k.lower(): v.lower() for k, v in (aliases or {}).items()}, stage=stage,
                  holding=holding, stage_purpose=stage_purpose)
    for name in list(yaws):  # "Needle Angles" belongs to whatever "needle" means in the scene
        key = scene.landmark(name)
        if key and key not in yaws:
            yaws[key] = yaws[name]
    scene.stage_target = scene.landmark(stage_target) if stage_target else None
    return scene


def scene_of(env: TaskEnv) -> Scene:
    stage = env.stage()
    target, purpose = env.stage_goals.get(stage, (None, ""))
    return scene_from_state({k: [float(v) for v in vals] for k, vals in env.textual_state().items()},
                            env.landmark_aliases, stage, target, env.holding(), purpose)


# What the text-only scene reads as "holding": the gripper's opening (x1000, as the textualized
# state prints it), with the gripper at the object: between fully shut on nothing and half open
# (hold "any"), or within the task's own band, where its demos grasp the object (hold "task",
# olaf.envs.base.TaskEnv.hold_opening).
HOLD_OPENING = (10, 55)
HOLD_RULES = ("any", "task")
DEFAULT_HOLD = "any"
HOLD_CM = 6.0
HOVER_CM = 8.0  # "get above" an object: this far above it


def hold_band(cls: type[TaskEnv], hold: str) -> tuple[int, int]:
    """The openings that read as holding for the task class ``cls`` under ``hold``."""
    if hold not in HOLD_RULES:
        raise OlafError(f"unknown setting hold {hold!r}; known: {', '.join(HOLD_RULES)}")
    if hold == "any":
        return HOLD_OPENING
    if cls.hold_opening is None:
        raise OlafError(f"task {cls.name!r} has no hold_opening, which hold 'task' reads: measure it on the "
                        "task's demos (benchmarks/development/demo_speed.py DEMOS --task NAME)")
    return cls.hold_opening


def text_only_scene(task: str, state_text: str, hold: str = DEFAULT_HOLD) -> Scene:
    """The scene from the textualized state alone, as a critic with no correction and no simulator
    would see it: positions and angles, the gripper's opening, and the task's description (its
    stages and what each is for, as the prompt's task paragraph gives them). The stage and whether
    the robot holds the object are *guessed* from those numbers, not read from the simulator: not
    holding -> the first stage (get to the object), or the grasping stage once over it within a hover
    height; holding and below the goal's hover height -> the
    lifting stage; holding otherwise -> the stage that carries it to the goal. ``hold``: which
    openings read as holding (``HOLD_RULES``)."""
    from olaf.envs import TASKS

    cls = TASKS.load(task)
    band = hold_band(cls, hold)
    state = parse_state_text(state_text)
    scene = scene_from_state(state, cls.landmark_aliases)
    grasp_name, _ = cls.stage_goals[cls.stages[0]]
    goal_name, _ = cls.stage_goals[cls.stages[3]]
    grasp, goal = scene.landmark(grasp_name), scene.landmark(goal_name)
    opening = state.get("Gripper Opening", [None])[0]
    near = grasp is not None and float(np.linalg.norm(scene.landmarks[grasp] - scene.robot_pos)) < HOLD_CM
    scene.holding = bool(near and opening is not None and band[0] < opening < band[1])
    stage = cls.stages[0]
    if grasp is not None and not scene.holding:
        offset = scene.landmarks[grasp] - scene.robot_pos
        if float(np.linalg.norm(offset[:2])) < 3.0 and -offset[2] < HOVER_CM + 2.0:
            stage = cls.stages[1]  # over the object and at most a hover above it: going down to grasp
    if scene.holding:
        low = goal is not None and scene.robot_pos[2] < scene.landmarks[goal][2] + HOVER_CM
        stage = cls.stages[2] if low else cls.stages[3]
    target, purpose = cls.stage_goals[stage]
    scene.stage, scene.stage_purpose = stage, purpose
    scene.stage_target = scene.landmark(target)
    return scene
