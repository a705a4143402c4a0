"""What every BC policy shares: its config fields, the observation encoder and the GMM loss."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from olaf.config import strict_from_dict
from olaf.data.schema import ACTION_DIM
from olaf.errors import ConfigError
from olaf.policies.gmm import GMMHead
from olaf.policies.resnet import ImageEncoder

DEFAULT_OBS_KEYS = ("robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "object")


def is_image_key(key: str) -> bool:
    return key.endswith("_image")


@dataclass
class PolicyConfig:
    """Fields shared by all policies; each policy's config adds its architecture."""

    obs_keys: tuple[str, ...] = DEFAULT_OBS_KEYS
    num_modes: int = 5
    lr: float = 1e-4
    weight_decay: float = 0.0
    batch_size: int = 16
    image_feature_dim: int = 64
    crop_ratio: float = 0.9
    resnet_width: int = 64

    presets: ClassVar[dict[str, dict[str, Any]]] = {}

    def __post_init__(self) -> None:
        self.obs_keys = tuple(self.obs_keys)
        if not self.obs_keys:
            raise ConfigError("obs_keys must name at least one observation")
        for name in ("num_modes", "batch_size", "image_feature_dim", "resnet_width"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.lr <= 0:
            raise ConfigError(f"lr must be > 0, got {self.lr}")
        if not 0.1 <= self.crop_ratio <= 1.0:
            raise ConfigError(f"crop_ratio must be in [0.1, 1], got {self.crop_ratio}")

    @property
    def history(self) -> int:
        return 1

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PolicyConfig:
        return strict_from_dict(cls, data)

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> PolicyConfig:
        if name not in cls.presets:
            raise ConfigError(f"unknown preset {name!r} for {cls.__name__}; known: {sorted(cls.presets)}")
        return cls.from_dict({**cls.presets[name], **overrides})


@dataclass
class Normalization:
    """Per-key mean and std of low-dim observations, stored with the model."""

    stats: dict[str, tuple[list[float], list[float]]] = field(default_factory=dict)

    @classmethod
    def fit(cls, arrays: dict[str, np.ndarray]) -> Normalization:
        stats = {}
        for key, data in arrays.items():
            if is_image_key(key):
                continue
            flat = data.reshape(data.shape[0], -1).astype(np.float64)
            std = flat.std(axis=0)
            stats[key] = (flat.mean(axis=0).tolist(), np.where(std < 1e-6, 1.0, std).tolist())
        return cls(stats)


class ObsEncoder(nn.Module):
    """Dict of (B, T, ...) observations -> (B, T, feature_dim) features."""

    def __init__(self, config: PolicyConfig, obs_shapes: dict[str, tuple[int, ...]], norm: Normalization) -> None:
        super().__init__()
        self.low_dim_keys = [k for k in config.obs_keys if not is_image_key(k)]
        self.image_keys = [k for k in config.obs_keys if is_image_key(k)]
        for key in self.low_dim_keys:
            mean, std = norm.stats[key]
            self.register_buffer(f"mean_{key}", torch.tensor(mean, dtype=torch.float32))
            self.register_buffer(f"std_{key}", torch.tensor(std, dtype=torch.float32))
        self.images = nn.ModuleDict({
            key: ImageEncoder(config.image_feature_dim, config.crop_ratio, config.resnet_width)
            for key in self.image_keys
        })
        self.feature_dim = sum(int(np.prod(obs_shapes[k])) for k in self.low_dim_keys)
        self.feature_dim += config.image_feature_dim * len(self.image_keys)

    def forward(self, obs: dict[str, torch.Tensor], generator: torch.Generator | None = None) -> torch.Tensor:
        parts = []
        for key in self.low_dim_keys:
            x = obs[key].float()
            x = x.reshape(*x.shape[:2], -1)
            parts.append((x - getattr(self, f"mean_{key}")) / getattr(self, f"std_{key}"))
        for key in self.image_keys:
            parts.append(self.images[key](obs[key], generator))
        return torch.cat(parts, dim=-1)


class BCPolicy(nn.Module, ABC):
    """Behaviour cloning with a GMM head over a backbone of the subclass's choosing."""

    name: ClassVar[str]

    def __init__(self, config: PolicyConfig, obs_shapes: dict[str, tuple[int, ...]], norm: Normalization) -> None:
        super().__init__()
        self.config = config
        self.obs_shapes = {k: tuple(v) for k, v in obs_shapes.items()}
        self.norm = norm
        self.encoder = ObsEncoder(config, self.obs_shapes, norm)
        self.backbone, out_dim = self.build_backbone(self.encoder.feature_dim)
        self.head = GMMHead(out_dim, ACTION_DIM, config.num_modes)

    @abstractmethod
    def build_backbone(self, in_dim: int) -> tuple[nn.Module, int]:
        """(module mapping (B, T, in_dim) encoded history to (B, F), F)."""

    def features(self, obs: dict[str, torch.Tensor], generator: torch.Generator | None = None) -> torch.Tensor:
        """Observation history (B, T, ...) -> features for the action at the last step (B, F)."""
        return self.backbone(self.encoder(obs, generator))

    def nll(self, obs: dict[str, torch.Tensor], actions: torch.Tensor,
            generator: torch.Generator | None = None) -> torch.Tensor:
        """Per-sample negative log-likelihood of the last step's action."""
        return -self.head.distribution(self.features(obs, generator)).log_prob(actions)

    @torch.no_grad()
    def act(self, obs: dict[str, torch.Tensor], generator: torch.Generator | None = None) -> torch.Tensor:
        return self.head.sample(self.features(obs), generator)
