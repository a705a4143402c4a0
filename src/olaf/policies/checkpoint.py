"""Self-describing checkpoints: a checkpoint alone rebuilds its policy.

A checkpoint holds the policy's name and config, observation keys and shapes, normalization
statistics, the task and env_args it was trained for, the code version, the weights and
(optionally) the training state for resuming. It is written atomically and read with
``weights_only=True``, so a checkpoint cannot run code when loaded.
"""

from __future__ import annotations

import hashlib
import io
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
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
    buffer = io.BytesIO()  # serialized in memory: a full disk fails in one plain write, not inside torch
    torch.save(payload, buffer)
    try:
        with atomic_write(path) as tmp:
            tmp.write_bytes(buffer.getbuffer())
    except OSError as exc:
        raise OlafError(f"cannot write the checkpoint {path}: {exc.strerror or exc} (an earlier one there is "
                        "kept as it was)") from None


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


def weights_fingerprint(path: str | Path) -> str:
    """The first 16 hex digits of a SHA-256 over a checkpoint's policy name, its config and its weights
    (the state dict, normalization buffers included: each tensor's name, dtype, shape and bytes, in name
    order). Two trainings made the same policy if and only if (up to a hash collision) these agree,
    whatever else the files hold (the code version, the training state, extras). The same policy can
    still act otherwise where inference rounds otherwise (benchmarks/RESULTS.md, "The same config on
    another day")."""
    payload = read_checkpoint(path)
    digest = hashlib.sha256(json.dumps([payload.get("policy"), payload.get("config")], sort_keys=True).encode())
    for name, tensor in sorted(payload["state_dict"].items()):
        if isinstance(tensor, torch.Tensor):
            digest.update(f"{name}:{tensor.dtype}:{tuple(tensor.shape)}".encode())
            digest.update(tensor.detach().contiguous().reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()[:16]


def _check_finite(path: str | Path, payload: dict[str, Any]) -> None:
    """Refuse weights or normalization statistics that are NaN or infinite: such a policy acts
    NaN (the simulator then fails far from the cause), so it is named here, at load."""
    state = payload.get("state_dict")
    if not isinstance(state, dict):
        raise OlafError(f"{path}: checkpoint has no weights (state_dict)")
    bad = [name for name, tensor in state.items()
           if isinstance(tensor, torch.Tensor) and tensor.is_floating_point() and not torch.isfinite(tensor).all()]
    for key, stats in (payload.get("normalization") or {}).items():
        try:
            finite = all(torch.isfinite(torch.as_tensor(np.asarray(part, dtype=np.float64))).all() for part in stats)
        except (TypeError, ValueError):
            finite = False
        if not finite:
            bad.append(f"normalization[{key}]")
    if bad:
        shown = ", ".join(bad[:5]) + (f" and {len(bad) - 5} more" if len(bad) > 5 else "")
        raise OlafError(f"{path}: the checkpoint holds NaN or infinite values in {shown} (training diverged, or "
                        "the file was damaged): refusing to load it")


def load_policy(path: str | Path) -> tuple[BCPolicy, PolicyInfo]:
    """Rebuild a policy (in eval mode) from a checkpoint file or a run folder."""
    payload = read_checkpoint(path)
    _check_finite(path, payload)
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
