"""The critic interface: a relabel query in, a decision out.

A :class:`Query` is everything a critic may use at one state: the task's text, the textualized
state, the :class:`~olaf.critic.intent.Scene` parsed from it, the correction (empty for the
no-feedback variant), the policy's original action, and, for the oracle only, the simulated
user's privileged intent. A :class:`Decision` is the critic's answer: a candidate index and a
gripper value (one-dimensional proposals) or a 7-D action (llm-gives / llm-edits), or a failure
with its reason. Every decision carries an audit record (prompts and answers, or the intent the
reader found) that the relabel log keeps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from olaf.critic.cache import Ledger
from olaf.critic.intent import Scene
from olaf.critic.proposals import Proposal


@dataclass
class Query:
    task: str
    task_text: str
    state_text: str
    scene: Scene
    correction: str
    original: np.ndarray
    kind: str = "long"  # the correction's feedback kind (long / short / none)
    privileged: dict[str, Any] | None = None  # the simulated user's intent (oracle only)


@dataclass
class Decision:
    ok: bool
    index: int | None = None
    grip: float | None = None  # -1 open, +1 closed; None: keep the original action's
    action_ints: list[int] | None = None
    error: str = ""
    audit: dict[str, Any] = field(default_factory=dict)

    def grip_name(self) -> str:
        return "keep" if self.grip is None else ("open" if self.grip < 0 else "close")


class Critic(Protocol):
    name: str
    proposal: Proposal
    ledger: Ledger

    def decide(self, query: Query) -> Decision:
        ...
