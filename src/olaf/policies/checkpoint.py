"""Self-describing checkpoints: a checkpoint alone rebuilds its policy.

A checkpoint holds the policy's name and config, observation keys and shapes, normalization
statistics, the task and env_args it was trained for, the code version, the weights and
(optionally) the training state for resuming. It is written atomically and read with
``weights_only=True``, so a checkpoint cannot run code when loaded.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

import olaf
from olaf.errors import OlafError
from olaf.files import atomic_write
from olaf.policies import POLICIES, POLICY_CONFIGS
from olaf.policies.base import BCPolicy, Normalization

FORMAT = "olaf-policy"
FORMAT_VERSION = 1


@dataclass
class PolicyInfo:
    policy: str
    task: str
    env_args: dict[str, Any]
    code_version: str
    extra: dict[str, Any]


def build_policy(name: str, config: dict[str, Any], obs_shapes: dict[str, tuple[int, ...]],
                 norm: Normalization) -> BCPolicy:
    config_obj = POLICY_CONFIGS.load(name).from_dict(config)
    return POLICIES.load(name)(config_obj, obs_shapes, norm)


def save_checkpoint(path: str | Path, policy: BCPolicy, task: str, env_args: dict[str, Any],
                    train_state: dict[str, Any] | None = None, extra: dict[str, Any] | None = None) -> None:
    config = asdict(policy.config)
    config["obs_keys"] = list(config["obs_keys"])
    payload = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "code_version": olaf.__version__,
        "policy": policy.name,
        "config": config,
        "obs_shapes": {k: list(v) for k, v in policy.obs_shapes.items()},
        "normalization": {k: [list(m), list(s)] for k, (m, s) in policy.norm.stats.items()},
        "task": task,
        "env_args": env_args,
        "state_dict": {k: v.detach().cpu() for k, v in policy.state_dict().items()},  # loads on any device
        "train_state": train_state,
        "extra": extra or {},
    }
    with atomic_write(path) as tmp:
        torch.save(payload, tmp)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if path.is_dir():
        path = path / "last.pt"
    if not path.exists():
        raise OlafError(f"{path}: no such checkpoint")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a damaged file
        raise OlafError(f"{path}: not a readable olaf checkpoint (corrupt or truncated?): "
                        f"{type(exc).__name__}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise OlafError(f"{path}: not an olaf policy checkpoint")
    if payload.get("format_version", 0) > FORMAT_VERSION:
        raise OlafError(f"{path}: checkpoint format {payload['format_version']} is newer than this olaf")
    return payload


def load_policy(path: str | Path) -> tuple[BCPolicy, PolicyInfo]:
    """Rebuild a policy (in eval mode) from a checkpoint file or a run folder."""
    payload = read_checkpoint(path)
    norm = Normalization({k: (m, s) for k, (m, s) in payload["normalization"].items()})
    shapes = {k: tuple(v) for k, v in payload["obs_shapes"].items()}
    try:
        policy = build_policy(payload["policy"], payload["config"], shapes, norm)
        policy.load_state_dict(payload["state_dict"])
    except (KeyError, RuntimeError, ValueError) as exc:
        raise OlafError(f"{path}: checkpoint does not match its policy: {exc}") from None
    policy.eval()
    info = PolicyInfo(payload["policy"], payload["task"], payload["env_args"], payload["code_version"],
                      payload.get("extra", {}))
    return policy, info
