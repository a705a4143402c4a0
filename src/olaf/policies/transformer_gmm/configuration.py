"""BC-Transformer-GMM: a causal transformer over the last ``context`` observations (the paper's)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from olaf.errors import ConfigError
from olaf.policies.base import PolicyConfig


@dataclass
class TransformerGMMConfig(PolicyConfig):
    context: int = 10
    embed_dim: int = 512
    num_layers: int = 6
    num_heads: int = 8
    dropout: float = 0.1  # embedding, attention and block-output dropout
    activation: str = "gelu"

    presets: ClassVar[dict[str, dict[str, Any]]] = {
        # The paper's hyperparameter table (about 19M parameters with two image encoders).
        "gpu": {"context": 10, "embed_dim": 512, "num_layers": 6, "num_heads": 8, "dropout": 0.1,
                "lr": 1e-4, "batch_size": 16},
        # 256-d, 4 layers: ~0.09 s per batch-16 step on one CPU thread here.
        "cpu": {"context": 10, "embed_dim": 256, "num_layers": 4, "num_heads": 4, "dropout": 0.1,
                "lr": 1e-4, "batch_size": 16},
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("context", "embed_dim", "num_layers", "num_heads"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.embed_dim % self.num_heads:
            raise ConfigError(f"embed_dim ({self.embed_dim}) must be divisible by num_heads ({self.num_heads})")
        if not 0.0 <= self.dropout < 1.0:
            raise ConfigError(f"dropout must be in [0, 1), got {self.dropout}")
        if self.activation not in ("gelu", "relu"):
            raise ConfigError(f"activation must be 'gelu' or 'relu', got {self.activation!r}")

    @property
    def history(self) -> int:
        return self.context
