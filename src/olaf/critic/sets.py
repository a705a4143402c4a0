"""Labelled correction sets: each sentence read by a reader at a reset scene of its task.

A set is a JSON list of ``{"text", "task", "motion", "gripper", "target", "style", "classes"}``
(``benchmarks/reader/sets``). A motion is read as meant when the reader's motion is the label's
(and, for "toward", its object is the label's object as the scene names it); a gripper command
when the gripper value is the label's.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from olaf.critic.scene import Scene
from olaf.errors import OlafError

FIELDS = ("text", "task", "motion", "gripper")


def load_set(path: str | Path) -> list[dict]:
    try:
        rows = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise OlafError(f"cannot read the correction set {path}: {exc}") from None
    if not isinstance(rows, list):
        raise OlafError(f"{path}: a correction set is a JSON list of objects")
    for i, row in enumerate(rows):
        missing = [f for f in FIELDS if not isinstance(row, dict) or f not in row]
        if missing:
            raise OlafError(f"{path}: item {i} lacks {missing}")
    return rows


def reset_scene(task: str, seed: int = 0) -> Scene:
    """The scene a critic sees at the task's reset (the objects' names and places)."""
    from olaf.critic.scene import scene_of
    from olaf.envs import make_env

    env = make_env(task)
    try:
        env.reset(seed=seed)
        return scene_of(env)
    finally:
        env.close()


def read_set(reader, rows: list[dict], scenes: dict[str, Scene]) -> tuple[list[dict], float]:
    """Each row with the reader's reading and whether its motion and gripper are right, and the
    mean seconds per correction."""
    out, seconds = [], 0.0
    for row in rows:
        scene = scenes[row["task"]]
        start = time.perf_counter()
        intent, detail = reader.read(row["text"], scene)
        seconds += time.perf_counter() - start
        motion_ok = intent.motion == row["motion"]
        if motion_ok and row["motion"] == "toward":
            motion_ok = intent.target == scene.landmark(row.get("target"))
        out.append({**row, "read_motion": intent.motion, "read_target": intent.target,
                    "read_gripper": intent.gripper, "read_by": detail.get("source", getattr(reader, "name", "")),
                    "motion_ok": bool(motion_ok), "gripper_ok": intent.gripper == row["gripper"]})
    return out, seconds / max(len(rows), 1)


def counts(scored: list[dict]) -> dict[str, int]:
    """Motions right, gripper commands right (of the sentences that give one), both right."""
    commands = [r for r in scored if r["gripper"] != "keep"]
    return {"n": len(scored), "motion": sum(r["motion_ok"] for r in scored), "commands": len(commands),
            "gripper_commands": sum(r["gripper_ok"] for r in commands),
            "gripper": sum(r["gripper_ok"] for r in scored),
            "both": sum(r["motion_ok"] and r["gripper_ok"] for r in scored)}
