"""Gaussian-mixture action head, as robomimic's GMM policies use (5 modes by default).

Means are squashed into the action bounds with tanh, scales are softplus plus a floor; training
maximises the mixture's log-likelihood. At evaluation the scales are shrunk to ``low_noise``
(robomimic's ``low_noise_eval``): the action is essentially the mean of a sampled mode.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import distributions as D
from torch import nn


class GMMHead(nn.Module):
    def __init__(self, in_dim: int, action_dim: int, num_modes: int = 5, min_std: float = 1e-4,
                 low_noise: float = 1e-4) -> None:
        super().__init__()
        self.action_dim = action_dim
        self.num_modes = num_modes
        self.min_std = min_std
        self.low_noise = low_noise
        self.mean = nn.Linear(in_dim, num_modes * action_dim)
        self.scale = nn.Linear(in_dim, num_modes * action_dim)
        self.logits = nn.Linear(in_dim, num_modes)

    def _means(self, features: torch.Tensor) -> torch.Tensor:
        shape = (*features.shape[:-1], self.num_modes, self.action_dim)
        return torch.tanh(self.mean(features).reshape(shape))

    def distribution(self, features: torch.Tensor) -> D.Distribution:
        means = self._means(features)
        scales = F.softplus(self.scale(features).reshape(means.shape)) + self.min_std
        components = D.Independent(D.Normal(means, scales), 1)
        return D.MixtureSameFamily(D.Categorical(logits=self.logits(features)), components)

    def sample(self, features: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """A low-noise sample: a mode drawn by its weight (with ``generator``), then its mean."""
        means = self._means(features)
        probs = torch.softmax(self.logits(features), dim=-1)
        return self._draw(means, probs, generator)

    def sample_rows(self, features: torch.Tensor, generators: list[torch.Generator]) -> torch.Tensor:
        """``sample`` for each of the first ``len(generators)`` rows (B, F) with its own generator:
        the head runs once on the whole batch; each row draws as ``sample`` on that row alone."""
        means = self._means(features)
        probs = torch.softmax(self.logits(features), dim=-1)
        return torch.cat([self._draw(means[r:r + 1], probs[r:r + 1], g) for r, g in enumerate(generators)])

    def _draw(self, means: torch.Tensor, probs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        modes = torch.multinomial(probs.reshape(-1, self.num_modes), 1, generator=generator).reshape(probs.shape[:-1])
        index = modes[..., None, None].expand(*modes.shape, 1, self.action_dim)
        chosen = torch.gather(means, -2, index).squeeze(-2)
        noise = torch.randn(chosen.shape, generator=generator) * self.low_noise
        return (chosen + noise).clamp(-1.0, 1.0)
