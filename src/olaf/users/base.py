"""The user side of the interaction loop: who watches the robot, stops it and corrects it.

Every kind of user (simulated, a person at a keyboard or in a browser) implements :class:`User`;
the loop in :mod:`olaf.interact` is the same for all of them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from olaf.envs.base import TaskEnv

FEEDBACK_KINDS = ("long", "short", "none")


@dataclass
class Correction:
    """A stop and what the user said there. ``intent`` is what the user meant, in structured
    form; simulated users know it (privileged), people leave it empty."""

    text: str
    kind: str
    mistake: str = ""
    intent: dict[str, Any] = field(default_factory=dict)
    onset: int = -1  # step the mistake was first noticed (-1: unknown)


class User(ABC):
    """Watches each robot step; may stop the robot with a correction, then may take over."""

    name: str = "user"

    @abstractmethod
    def reset(self, env: TaskEnv, seed: int) -> None:
        """A new episode starts in ``env``."""

    @abstractmethod
    def observe(self, env: TaskEnv, action: np.ndarray) -> Correction | None:
        """Called after each robot step (``action`` is what the robot did): a correction stops it."""

    def wants_to_intervene(self) -> bool:
        """After a stop: take over the robot (teleoperation) instead of ending the episode."""
        return False

    def intervene(self, env: TaskEnv) -> np.ndarray | None:
        """During an intervention: the user's action, or None to hand control back."""
        return None
