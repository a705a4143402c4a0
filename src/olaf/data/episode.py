"""One episode in memory, recorded step by step and stored as one ``data/demo_<i>`` group."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from olaf.data.schema import ActionMode


@dataclass
class Episode:
    """Arrays are stacked over the episode's T steps; ``extras`` holds further per-step arrays
    (labels added by later stages), ``tables`` named groups of equal-length columns (one row per
    stop, say) and ``attrs`` scalar metadata (JSON-able values)."""

    obs: dict[str, np.ndarray]
    next_obs: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    states: np.ndarray
    action_modes: np.ndarray
    attrs: dict[str, Any] = field(default_factory=dict)
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    tables: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.actions.shape[0])


class EpisodeRecorder:
    """Accumulates (obs, action, reward, next_obs) steps; :meth:`finish` stacks them."""

    def __init__(self) -> None:
        self._obs: list[dict[str, np.ndarray]] = []
        self._next_obs: list[dict[str, np.ndarray]] = []
        self._actions: list[np.ndarray] = []
        self._rewards: list[float] = []
        self._dones: list[bool] = []
        self._states: list[np.ndarray] = []
        self._modes: list[int] = []

    def __len__(self) -> int:
        return len(self._actions)

    def add(
        self,
        obs: dict[str, np.ndarray],
        state: np.ndarray,
        action: np.ndarray,
        reward: float,
        next_obs: dict[str, np.ndarray],
        done: bool,
        mode: ActionMode,
    ) -> None:
        self._obs.append({k: np.array(v) for k, v in obs.items()})
        self._states.append(np.array(state))
        self._actions.append(np.array(action, dtype=np.float64))
        self._rewards.append(float(reward))
        self._next_obs.append({k: np.array(v) for k, v in next_obs.items()})
        self._dones.append(bool(done))
        self._modes.append(int(mode))

    def finish(self, attrs: dict[str, Any] | None = None) -> Episode:
        if not self._actions:
            raise ValueError("cannot finish an episode with no steps")
        keys = list(self._obs[0])
        return Episode(
            obs={k: np.stack([o[k] for o in self._obs]) for k in keys},
            next_obs={k: np.stack([o[k] for o in self._next_obs]) for k in keys},
            actions=np.stack(self._actions),
            rewards=np.asarray(self._rewards, dtype=np.float64),
            dones=np.asarray(self._dones, dtype=np.int64),
            states=np.stack(self._states),
            action_modes=np.asarray(self._modes, dtype=np.int8),
            attrs=dict(attrs or {}),
        )
