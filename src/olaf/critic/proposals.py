"""Action proposals: which actions the critic chooses among, and how a choice becomes the action.

Prompt integers are actions times 100 (the paper's scale): a unit move of 0.2 shows as 20, the
gripper as -100 (open) / 100 (closed).

- ``onedim+original`` (the paper's method, our default): one-dimensional unit moves (+/- x, y, z,
  yaw), scaled by ``scale`` and *added* to the policy's original action, clipped to [-1, 1].
- ``onedim+aligned`` (ours): the same candidates and choice, applied so the step moves the corrected
  way: on the chosen axis the action becomes ``sign * max(scale, sign * original)`` (the
  original's component is kept where it already moves that way at least ``scale``), the other
  dimensions stay the policy's. ``onedim+original`` leaves a step that moved the other way faster
  than ``scale`` still moving the other way, i.e. teaches the mistake it was meant to correct.
- ``onedim``: the chosen move *replaces* the action.
- ``llm-gives``: the critic writes a 7-D action.
- ``llm-edits``: the critic is shown the original action and returns an edited one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from olaf.critic.intent import AXIS_INDEX, ONEDIM_MOVES
from olaf.errors import OlafError

PROMPT_SCALE = 100
PROPOSALS = ("onedim+original", "onedim+aligned", "onedim", "llm-gives", "llm-edits")
DEFAULT_PROPOSAL = "onedim+original"
DEFAULT_SCALE = 0.2  # the paper's unit move, in action units


def check_proposal(name: str) -> str:
    if name not in PROPOSALS:
        raise OlafError(f"unknown proposal method {name!r}; known: {', '.join(PROPOSALS)}")
    return name


def to_ints(action: np.ndarray) -> list[int]:
    return [int(round(float(v) * PROMPT_SCALE)) for v in action]


def gripper_value(grip: str, original: np.ndarray) -> float:
    """-1 open, +1 closed; "keep" keeps what the robot commanded."""
    if grip == "open":
        return -1.0
    if grip == "close":
        return 1.0
    return 1.0 if float(original[6]) > 0 else -1.0


@dataclass(frozen=True)
class Proposal:
    method: str = DEFAULT_PROPOSAL
    scale: float = DEFAULT_SCALE

    def __post_init__(self) -> None:
        check_proposal(self.method)
        if not 0.0 < self.scale <= 1.0:
            raise OlafError(f"proposal scale must be in (0, 1], got {self.scale}")

    @property
    def chooses(self) -> bool:
        """True when the critic picks a candidate index (the one-dimensional methods)."""
        return self.method in ("onedim+original", "onedim+aligned", "onedim")

    def move(self, index: int, grip: float) -> np.ndarray:
        axis, sign = ONEDIM_MOVES[index]
        delta = np.zeros(7)
        delta[AXIS_INDEX[axis]] = sign * self.scale
        delta[6] = grip
        return delta

    def candidates(self, grip: float) -> list[np.ndarray]:
        return [self.move(i, grip) for i in range(len(ONEDIM_MOVES))]

    def choices_text(self, grip: float | None, original: np.ndarray) -> str:
        """The prompt's list of actions (with ``grip`` = None the grip column reads 'grip')."""
        if not self.chooses:
            if self.method == "llm-edits":
                return f"Original Action: [{' '.join(f'{v:4d}' for v in to_ints(original))}]"
            return ""
        lines = ["Action Choices:", ""]
        for i, candidate in enumerate(self.candidates(1.0 if grip is None else grip)):
            values = [f"{v:4d}" for v in to_ints(candidate)]
            if grip is None:
                values[-1] = "grip"
            lines.append(f"Action {i}: [{' '.join(values)}]")
        return "\n".join(lines)

    def apply(self, original: np.ndarray, index: int | None = None, grip: float | None = None,
              action_ints: list[int] | None = None) -> np.ndarray:
        """The relabeled action for a step whose policy action was ``original``."""
        original = np.asarray(original, dtype=np.float64)
        if self.chooses:
            if index is None or grip is None:
                raise ValueError(f"{self.method} needs a candidate index and a grip value")
            axis, sign = ONEDIM_MOVES[index]
            i = AXIS_INDEX[axis]
            action = np.zeros(7) if self.method == "onedim" else original.copy()
            if self.method == "onedim+aligned":
                action[i] = sign * max(self.scale, sign * float(original[i]))
            else:
                action[i] += sign * self.scale
            action[6] = grip
        else:
            if action_ints is None or len(action_ints) != 7:
                raise ValueError(f"{self.method} needs a 7-D action")
            action = np.asarray(action_ints, dtype=np.float64) / PROMPT_SCALE
            if grip is not None:
                action[6] = grip
        return np.clip(action, -1.0, 1.0)
