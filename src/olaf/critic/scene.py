"""Scenes and queries from a task environment (or from a textualized state alone)."""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from olaf.critic.base import Query
from olaf.critic.intent import Scene
from olaf.envs.base import TaskEnv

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
    angles = state.get("Robot Angles", [0.0, 0.0, 0.0])
    if robot is None or len(robot) != 3:
        raise ValueError("the textualized state has no 'Robot Position: [x y z]' line")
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


def query_at(env: TaskEnv, state: np.ndarray, correction: str, original: np.ndarray, kind: str = "long",
             privileged: dict[str, Any] | None = None) -> Query:
    """The query for the simulator state ``state`` (restored into ``env``)."""
    env.set_state(state)
    return Query(task=env.name, task_text=env.task_text(), state_text=env.state_text(), scene=scene_of(env),
                 correction=correction, original=np.asarray(original, dtype=np.float64), kind=kind,
                 privileged=privileged)
