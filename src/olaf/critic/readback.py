"""What the critic made of a person's correction, said back to them before it is used.

At a stop the person's words are read by the same critic that will relabel the episode, at the
same state (the stop's) and with the same original action (the policy's last), so the read-back
is the relabel the K steps before the stop will get, under the rule that will relabel them: the
paper's ("left, keep the gripper: +y (left) by 0.2 on each of the 15 steps before the stop") or
the grounded rule (a full action from each step's own state; said with the action it gives at the
stop). A misread ("scoot back the other way" read as *right*) is seen at once, and the person can
rephrase before the episode is saved.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from olaf.critic import DEFAULT_CRITIC
from olaf.critic.base import Decision, Query
from olaf.critic.intent import ONEDIM_MOVES
from olaf.critic.scene import DEFAULT_HOLD, scene_of, text_only_scene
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


def describe_grounded(action: np.ndarray | None, k: int) -> str:
    """The grounded rule's relabel in words, with the action it gives at the stop's state text."""
    if action is None:
        return "nothing: the state text gives nothing to ground these words in"
    parts = [f"{MOVE_WORDS[(axis, 1 if action[i] > 0 else -1)]} {abs(action[i]):.2f}"
             for i, axis in enumerate(("x", "y", "z")) if abs(action[i]) >= 0.05]
    if abs(action[5]) >= 0.05:
        parts.append(f"{MOVE_WORDS[('yaw', 1 if action[5] > 0 else -1)]} {abs(action[5]):.2f}")
    parts.append("gripper " + ("closed" if action[6] > 0 else "open"))
    return (f"a full action on each of the {k} steps before the stop, from that step's own state (grounded "
            f"rule); here: {', '.join(parts)}")


class Reader:
    """Reads corrections with a critic at the robot's current state (call from the thread that owns
    the environment). The critic is built on first use, or ahead of time by :meth:`warm` (the
    embedded model takes seconds to load). ``grounded``: the grounded rule's settings (``other``,
    ``gripper``, ``yaw`` and optionally ``hold``, as olaf.relabel.RelabelConfig names them) where the
    episodes will be relabeled by that rule, so the read-back says its move; None: the paper's rule."""

    def __init__(self, critic: str = DEFAULT_CRITIC, k: int = DEFAULT_K, scale: float | None = None,
                 grounded: Mapping[str, str] | None = None) -> None:
        from olaf.critic.proposals import DEFAULT_SCALE

        self.name, self.k, self.grounded = critic, k, grounded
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
        if decision.ok and self.grounded is not None:
            move = ("nothing: the grounded rule needs a reader's intent, which this critic does not give"
                    if not isinstance(decision.audit.get("intent"), dict) else
                    describe_grounded(self._grounded(env, query, decision), self.k))
        return ReadBack(text, decision.ok, intent, move, decision.index, decision.grip_name(), decision.error,
                        time.perf_counter() - start)

    def _grounded(self, env: TaskEnv, query: Query, decision: Decision) -> np.ndarray | None:
        """The grounded rule's action at the stop, from its state text alone (as the relabel does)."""
        from olaf.critic.ground import grounded_action
        from olaf.critic.intent import Intent

        # the stop is the window's first and last step here
        scene = text_only_scene(env.name, query.state_text, self.grounded.get("hold", DEFAULT_HOLD))
        return grounded_action(Intent(**decision.audit["intent"]), scene, scene, query.original,
                               self.grounded["other"], scene, self.grounded["gripper"], self.grounded["yaw"])
