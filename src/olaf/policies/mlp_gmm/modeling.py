from __future__ import annotations

from torch import nn

from olaf.policies.base import BCPolicy
from olaf.policies.mlp_gmm.configuration import MLPGMMConfig


class LastStepMLP(nn.Module):
    def __init__(self, in_dim: int, hidden: tuple[int, ...], dropout: float) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for size in hidden:
            layers += [nn.Linear(in_dim, size), nn.ReLU(), nn.Dropout(dropout)]
            in_dim = size
        self.net = nn.Sequential(*layers)

    def forward(self, x):  # (B, T, F) -> (B, H): only the current step is used
        return self.net(x[:, -1])


class MLPGMMPolicy(BCPolicy):
    name = "mlp-gmm"
    config: MLPGMMConfig

    def build_backbone(self, in_dim: int) -> tuple[nn.Module, int]:
        return LastStepMLP(in_dim, self.config.hidden, self.config.dropout), self.config.hidden[-1]
