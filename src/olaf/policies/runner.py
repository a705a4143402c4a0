"""Run a trained policy step by step: keeps the observation history, samples seeded actions.

:class:`PolicyRunner` runs one rollout; :class:`BatchedRunner` runs several in one forward pass
per step. Float32 inference on CPU is not batch-invariant (a row computed alone, as a GEMV, and
the same row inside a batch differ at round-off: ``benchmarks/speed/batch_invariance.py``), so the
batched runner runs every forward pass at one fixed width (``WIDTH`` rows, padded with copies of a
live row): at a fixed width of 4, a row's result does not depend on its place or on the other
rows (``tests/policies/test_runner.py`` checks it), so a rollout's actions do not depend on the
number of slots, on which rollouts share its passes, or on how many are live. They do differ at
round-off from :class:`PolicyRunner`'s (width 1)."""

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
        return self.policy.act(self.history_batch(obs), self.generator)[0].numpy().astype(np.float64)

    def history_batch(self, obs: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        """Add ``obs`` to the history; the history as a batch of one, (1, T, ...) per key."""
        frame = {k: np.asarray(obs[k]) for k in self.keys}
        if not self._frames:
            self._frames.extend([frame] * self.history)
        else:
            self._frames.append(frame)
        return {k: torch.as_tensor(np.stack([f[k] for f in self._frames]))[None] for k in self.keys}


WIDTH = 4  # every batched forward pass has this many rows: the narrowest measured row-independent here


class BatchedRunner:
    """``slots`` rollouts side by side: each slot keeps its own history and generator, as a
    :class:`PolicyRunner` does; :meth:`act` computes the live slots' actions in forward passes of
    exactly ``WIDTH`` rows (the last padded with copies of a live row), so a slot's actions are
    the same whatever the number of slots, the other rollouts, or the slot it runs in."""

    def __init__(self, policy: BCPolicy, slots: int) -> None:
        if slots < 1:
            raise OlafError(f"a batched runner needs at least one slot, got {slots}")
        self.policy = policy.eval()
        self.runners = [PolicyRunner(policy) for _ in range(slots)]

    def reset(self, slot: int, seed: int) -> None:
        self.runners[slot].reset(seed)

    def check_obs(self, obs: dict[str, np.ndarray]) -> None:
        self.runners[0].check_obs(obs)

    @torch.no_grad()
    def act(self, obs: dict[int, dict[str, np.ndarray]]) -> dict[int, np.ndarray]:
        """Each live slot's action for its observation (``{slot: obs}``, one or more slots)."""
        if not obs:
            raise OlafError("act needs the observation of at least one live slot")
        slots = sorted(obs)
        histories = {s: self.runners[s].history_batch(obs[s]) for s in slots}
        actions: dict[int, np.ndarray] = {}
        for start in range(0, len(slots), WIDTH):
            chunk = slots[start:start + WIDTH]
            rows = [histories[s] for s in chunk]
            rows += [rows[0]] * (WIDTH - len(rows))  # padding: copies of a live row
            batch = {k: torch.cat([r[k] for r in rows]) for k in self.runners[0].keys}
            generators = [self.runners[s].generator for s in chunk]
            drawn = self.policy.head.sample_rows(self.policy.features(batch), generators)
            actions.update({s: a.numpy().astype(np.float64) for s, a in zip(chunk, drawn, strict=True)})
        return actions
