"""What the critic made of a person's correction, said back to them before it is used.

At a stop the person's words are read by the same critic that will relabel the episode, at the
same state (the stop's) and with the same original action (the policy's last), so the read-back
is the relabel the K steps before the stop will get: "left, keep the gripper: +y (left) by 0.2 on
each of the 15 steps before the stop". A misread ("scoot back the other way" read as *right*)
is seen at once, and the person can rephrase before the episode is saved.
"""

from __future__ import annotations

import threading
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from olaf.critic import DEFAULT_CRITIC
from olaf.critic.base import Decision, Query
from olaf.critic.intent import ONEDIM_MOVES
from olaf.critic.scene import scene_of
from olaf.data.interactions import DEFAULT_K
from olaf.envs.base import TaskEnv

MOVE_WORDS = {("x", 1): "forward", ("x", -1): "backward", ("y", 1): "left", ("y", -1): "right",
              ("z", 1): "up", ("z", -1): "down", ("yaw", 1): "turn counterclockwise",
              ("yaw", -1): "turn clockwise"}
MOTION_WORDS = {"rotate_cw": "turn clockwise", "rotate_ccw": "turn counterclockwise", "rotate": "turn to match",
                "toward": "toward", "none": "no direction"}
GRIP_WORDS = {"open": "open the gripper", "close": "close the gripper", "keep": "keep the gripper"}


@dataclass
class ReadBack:
    text: str
    ok: bool
    intent: str  # the reading, in words: "left, keep the gripper"
    move: str  # the relabel, in words: "+y (left) by 0.2 on each of the 15 steps before the stop"
    index: int | None = None
    grip: str = "keep"
    error: str = ""
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def line(self) -> str:
        if not self.ok:
            return f'read as: {self.intent or "?"}; no relabel ({self.error})'
        return f"read as: {self.intent}. relabel: {self.move}"


def describe(decision: Decision, scale: float, k: int) -> tuple[str, str]:
    """(the intent in words, the relabel in words) of a grounded or LLM critic's decision."""
    intent = decision.audit.get("intent") or {}
    words = []
    if intent:
        motion = intent.get("motion", "none")
        target = intent.get("target")
        motion_words = {"forward": "forward", "backward": "backward", "left": "left", "right": "right",
                        "up": "up", "down": "down"}.get(motion) or MOTION_WORDS.get(motion, motion)
        words.append(f"{motion_words} the {target}" if target and motion in ("toward", "rotate") else motion_words)
        words.append(GRIP_WORDS.get(intent.get("gripper", "keep"), "keep the gripper"))
    if decision.index is None:
        return ", ".join(words), ""
    axis, sign = ONEDIM_MOVES[decision.index]
    state = {"keep": "as the policy had it", "open": "open", "close": "closed"}[decision.grip_name()]
    grip = f"gripper {state}"
    if intent and intent.get("gripper", "keep") == "keep":
        grip = f"gripper as the policy had it ({state})"
    move = (f"{'+' if sign > 0 else '-'}{axis} ({MOVE_WORDS[(axis, sign)]}) by {scale:g}, {grip}, on each of the "
            f"{k} steps before the stop")
    if not words:  # an LLM critic: its choice is the reading
        words = [MOVE_WORDS[(axis, sign)], f"{decision.grip_name()} the gripper"]
    return ", ".join(words), move


class Reader:
    """Reads corrections with a critic at the robot's current state (call from the thread that owns
    the environment). The critic is built on first use, or ahead of time by :meth:`warm` (the
    embedded model takes seconds to load)."""

    def __init__(self, critic: str = DEFAULT_CRITIC, k: int = DEFAULT_K, scale: float | None = None) -> None:
        from olaf.critic.proposals import DEFAULT_SCALE

        self.name, self.k = critic, k
        self.scale = DEFAULT_SCALE if scale is None else scale
        self._critic = None
        self._lock = threading.Lock()

    def critic(self):
        with self._lock:
            if self._critic is None:
                from olaf.critic import make_critic, warm_critic
                from olaf.critic.proposals import Proposal

                self._critic = make_critic(self.name, Proposal(scale=self.scale), cache_dir=None)
                warm_critic(self.name)
            return self._critic

    def warm(self) -> threading.Thread:
        thread = threading.Thread(target=self.critic, daemon=True)
        thread.start()
        return thread

    def read(self, env: TaskEnv, text: str, action: np.ndarray) -> ReadBack:
        start = time.perf_counter()
        query = Query(task=env.name, task_text=env.task_text(), state_text=env.state_text(), scene=scene_of(env),
                      correction=text, original=np.asarray(action, dtype=np.float64), kind="person")
        try:
            decision = self.critic().decide(query)
        except Exception as exc:  # a critic that cannot answer (an endpoint down): said, not hidden
            return ReadBack(text, False, "", "", error=str(exc), seconds=time.perf_counter() - start)
        intent, move = describe(decision, self.scale, self.k)
        return ReadBack(text, decision.ok, intent, move, decision.index, decision.grip_name(), decision.error,
                        time.perf_counter() - start)
