"""Run a trained policy step by step: keeps the observation history, samples seeded actions."""

from __future__ import annotations

from collections import deque

import numpy as np
import torch

from olaf.errors import OlafError
from olaf.policies.base import BCPolicy


class PolicyRunner:
    def __init__(self, policy: BCPolicy, seed: int = 0) -> None:
        self.policy = policy.eval()
        self.keys = policy.config.obs_keys
        self.history = policy.config.history
        self._frames: deque[dict[str, np.ndarray]] = deque(maxlen=self.history)
        self.generator = torch.Generator().manual_seed(seed)

    def reset(self, seed: int) -> None:
        self._frames.clear()
        self.generator.manual_seed(seed)

    def check_obs(self, obs: dict[str, np.ndarray]) -> None:
        missing = [k for k in self.keys if k not in obs]
        if missing:
            raise OlafError(f"the environment does not give the policy's observations {missing}")
        for key in self.keys:
            want = self.policy.obs_shapes[key]
            if tuple(np.shape(obs[key])) != want:
                raise OlafError(f"observation {key!r} has shape {np.shape(obs[key])}, the policy expects {want}")

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        frame = {k: np.asarray(obs[k]) for k in self.keys}
        if not self._frames:
            self._frames.extend([frame] * self.history)
        else:
            self._frames.append(frame)
        batch = {k: torch.as_tensor(np.stack([f[k] for f in self._frames]))[None] for k in self.keys}
        return self.policy.act(batch, self.generator)[0].numpy().astype(np.float64)
