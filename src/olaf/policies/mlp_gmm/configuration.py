"""BC-MLP-GMM: an MLP over the current observation (robomimic's BC with a GMM head)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from olaf.errors import ConfigError
from olaf.policies.base import PolicyConfig


@dataclass
class MLPGMMConfig(PolicyConfig):
    hidden: tuple[int, ...] = (1024, 1024)
    dropout: float = 0.0

    presets: ClassVar[dict[str, dict[str, Any]]] = {
        # robomimic's BC-GMM defaults.
        "gpu": {"hidden": (1024, 1024), "lr": 1e-4, "batch_size": 100},
        # Small and fast enough to train many seeds on 2 CPU cores.
        "cpu": {"hidden": (256, 256), "lr": 1e-3, "batch_size": 100},
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        self.hidden = tuple(int(h) for h in self.hidden)
        if not self.hidden or min(self.hidden) < 1:
            raise ConfigError(f"hidden must be a non-empty list of positive sizes, got {self.hidden}")
        if not 0.0 <= self.dropout < 1.0:
            raise ConfigError(f"dropout must be in [0, 1), got {self.dropout}")
