"""Behaviour cloning on one or more datasets, with per-sample weights, evaluation and resume.

A run folder holds ``config.json`` (everything needed to reproduce it), ``last.pt`` (resumable),
``epoch_<k>.pt`` at each evaluation, and ``metrics.json`` (loss per epoch, success per eval,
best and last). Each epoch's randomness (batch sampling, crops, dropout) comes from a generator
seeded by (seed, epoch), so a run resumed from ``last.pt`` reaches the same weights as one that
never stopped.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tqdm import tqdm

from olaf.config import strict_from_dict
from olaf.data.sequence import SequenceDataset, recorded_obs_keys
from olaf.errors import ConfigError, OlafError
from olaf.files import atomic_write
from olaf.policies import POLICY_CONFIGS
from olaf.policies.base import BCPolicy, Normalization
from olaf.policies.checkpoint import build_policy, load_policy, read_checkpoint, save_checkpoint
from olaf.policies.device import autocast, check_precision, resolve_device
from olaf.policies.recipe import WeightAverage, check_recipe, lr_factor
from olaf.policies.weighting import check_scheme, class_mix, scheme_weights
from olaf.seeds import EVAL_SEED_BASE

if TYPE_CHECKING:
    from olaf.evaluate import Rollouts

WEIGHTINGS = ("sampling", "loss")


@dataclass
class TrainConfig:
    data: list[str] = field(default_factory=list)
    data_weights: list[float] | None = None
    policy: str = "transformer-gmm"
    preset: str = "cpu"
    policy_overrides: dict[str, Any] = field(default_factory=dict)
    epochs: int = 50
    steps_per_epoch: int = 500
    seed: int = 0
    weighting: str = "sampling"
    scheme: str = "uniform"  # sample weighting scheme (olaf.policies.weighting)
    scheme_options: dict[str, float] = field(default_factory=dict)
    init: str | None = None  # start from this checkpoint's weights (None: from scratch)
    eval_every: int = 0
    eval_n: int = 50
    eval_seed: int = EVAL_SEED_BASE  # the first rollout seed of every evaluation during training
    eval_workers: int = 1
    eval_horizon: int | None = None
    threads: int = 1
    allow_incomplete: bool = False  # train on datasets whose run stopped early (they say so)
    device: str = "auto"  # auto, cpu, cuda, cuda:N, mps (olaf.policies.device)
    precision: str = "fp32"  # or bf16: autocast for the forward pass
    # how the weights are optimized (olaf.policies.recipe; RECIPES names sets of these)
    ema_decay: float = 0.0  # > 0: checkpoints hold an exponential moving average of the weights
    lr_schedule: str = "constant"  # or "cosine" (down to a tenth of lr at the last step)
    warmup_steps: int = 0  # linear learning-rate warm-up over the first steps
    grad_clip: float = 0.0  # > 0: the gradient's norm is clipped to it

    def __post_init__(self) -> None:
        POLICY_CONFIGS.check(self.policy)
        if not self.data:
            raise ConfigError("data must name at least one dataset")
        if self.data_weights is not None and len(self.data_weights) != len(self.data):
            raise ConfigError("data_weights must give one weight per dataset")
        for name in ("epochs", "steps_per_epoch", "eval_n", "eval_workers", "threads"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.eval_every < 0:
            raise ConfigError(f"eval_every must be >= 0 (0: no evaluation), got {self.eval_every}")
        if self.weighting not in WEIGHTINGS:
            raise ConfigError(f"weighting must be one of {WEIGHTINGS}, got {self.weighting!r}")
        check_scheme(self.scheme)
        check_precision(self.precision)
        check_recipe(self.ema_decay, self.lr_schedule, self.warmup_steps, self.grad_clip)
        self.policy_config()  # fail early on a bad preset or override

    def policy_config(self, obs_keys: list[str] | None = None) -> Any:
        """The policy's settings: its preset with the overrides; ``obs_keys`` (what the data says to
        train on) replaces the preset's observation keys unless an override sets them."""
        defaults = {"obs_keys": obs_keys} if obs_keys else {}
        return POLICY_CONFIGS.load(self.policy).preset(self.preset, **{**defaults, **self.policy_overrides})

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        return strict_from_dict(cls, data)


def _epoch_generator(seed: int, epoch: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed * 1_000_003 + epoch)


def sample_indices(weights: np.ndarray, count: int, weighting: str, generator: torch.Generator) -> np.ndarray:
    """Sample indices: by weight (``sampling``) or uniformly over samples of non-zero weight
    (``loss``, where the weights then scale each sample's loss). Zero weight never appears."""
    w = torch.as_tensor(weights, dtype=torch.float64)
    if float(w.sum()) <= 0:
        raise OlafError("every sample has weight 0: nothing to train on")
    probs = w if weighting == "sampling" else (w > 0).double()
    return torch.multinomial(probs, count, replacement=True, generator=generator).numpy()


def _to_device(array: np.ndarray, device: torch.device) -> torch.Tensor:
    """A batch array on ``device`` (through pinned memory, asynchronously, for a CUDA GPU)."""
    tensor = torch.as_tensor(array)
    if device.type == "cuda":
        return tensor.pin_memory().to(device, non_blocking=True)
    return tensor.to(device)


def train_epoch(policy: BCPolicy, optimizer: torch.optim.Optimizer, data: SequenceDataset,
                config: TrainConfig, epoch: int, progress: bool = True, device: torch.device | None = None,
                average: WeightAverage | None = None) -> float:
    generator = _epoch_generator(config.seed, epoch)
    device = device or torch.device("cpu")
    torch.manual_seed(config.seed * 1_000_003 + epoch)  # dropout
    batch_size = policy.config.batch_size
    indices = sample_indices(data.weights, config.steps_per_epoch * batch_size, config.weighting, generator)
    policy.train()
    losses = []
    bar = tqdm(range(config.steps_per_epoch), desc=f"epoch {epoch}", unit="step", disable=not progress,
               leave=False)
    for step in bar:
        batch = indices[step * batch_size:(step + 1) * batch_size]
        obs, actions, weights = data.batch(batch)
        with autocast(device, config.precision):
            nll = policy.nll({k: _to_device(v, device) for k, v in obs.items()}, _to_device(actions, device),
                             generator).float()
        if config.weighting == "loss":
            w = _to_device(weights, device).to(nll.dtype)
            loss = (nll * w).sum() / w.sum()
        else:
            loss = nll.mean()
        optimizer.zero_grad()
        loss.backward()
        if config.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(policy.parameters(), config.grad_clip)
        done = (epoch - 1) * config.steps_per_epoch + step  # optimizer steps before this one
        factor = lr_factor(done, config.epochs * config.steps_per_epoch, config.lr_schedule, config.warmup_steps)
        for group in optimizer.param_groups:
            group["lr"] = policy.config.lr * factor
        optimizer.step()
        if average is not None:
            average.update(policy)
        losses.append(float(loss.detach()))
        if step % 20 == 0:
            bar.set_postfix(loss=f"{np.mean(losses[-20:]):.3f}")
    return float(np.mean(losses))


def _write_json(path: Path, data: Any) -> None:
    with atomic_write(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2))


def _summary(evals: list[dict[str, Any]]) -> dict[str, Any]:
    if not evals:
        return {}
    best = max(evals, key=lambda e: (e["success_rate"], -e["epoch"]))
    return {"best_success_rate": best["success_rate"], "best_epoch": best["epoch"],
            "last_success_rate": evals[-1]["success_rate"], "last_epoch": evals[-1]["epoch"]}


def train(config: TrainConfig, out: str | Path, resume: bool = False, overwrite: bool = False,
          progress: bool = True, rollouts: Rollouts | None = None) -> dict[str, Any]:
    """Train (or resume) a run in ``out``; returns the metrics written to ``metrics.json``.
    Evaluations run in ``eval_workers`` local processes, or as ``rollouts`` says; the simulator
    is imported only then (a run without evaluation trains where robosuite is not installed)."""

    out = Path(out)
    last = out / "last.pt"
    if out.exists() and any(out.iterdir()) and not (resume or overwrite):
        raise OlafError(f"{out} already holds a run; pass --resume to continue it or --overwrite to replace it")
    if resume and last.exists():
        saved = TrainConfig.from_dict(json.loads((out / "config.json").read_text()))
        # how fast or where, not what: a resume may change them (a GPU run may resume on a CPU)
        neutral = ("eval_workers", "threads", "device")
        if {**asdict(saved), **{k: 0 for k in neutral}} != {**asdict(config), **{k: 0 for k in neutral}}:
            raise OlafError(f"{out}/config.json differs from this run's config; resume with the same arguments")
    device = resolve_device(config.device)  # one clear line if the device is not usable
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.threads)
    init = None
    if config.init:  # fine-tune: the checkpoint's architecture, settings and normalization
        init, info = load_policy(config.init)
        if init.name != config.policy:
            raise OlafError(f"init checkpoint {config.init} is a {init.name} policy; this run trains {config.policy}")
    policy_config = init.config if init is not None else config.policy_config(recorded_obs_keys(config.data[0]))
    data = SequenceDataset(config.data, policy_config.obs_keys, policy_config.history, config.data_weights,
                           allow_incomplete=config.allow_incomplete)
    if init is not None and info.task != data.task:
        raise OlafError(f"init checkpoint {config.init} is for task {info.task!r}, the data for {data.task!r}")
    data.weights = data.weights * scheme_weights(config.scheme, data.labels, data.status, **config.scheme_options)
    if not data.weights.sum() > 0:
        raise OlafError(f"every sample has weight 0 under scheme {config.scheme!r} and data weights "
                        f"{config.data_weights or 'all 1'}: nothing to train on (hg-dagger needs demos or "
                        "interventions; a --data-weight of 0 drops a whole dataset)")
    torch.manual_seed(config.seed)
    if init is not None:
        policy = init
    else:
        policy = build_policy(config.policy, asdict(policy_config), data.obs_shapes, Normalization.fit(data.obs))
    policy.to(device)
    optimizer = torch.optim.Adam(policy.parameters(), lr=policy_config.lr, weight_decay=policy_config.weight_decay)
    average = WeightAverage(policy, config.ema_decay) if config.ema_decay > 0 else None
    metrics: dict[str, Any] = {"epochs": [], "evals": []}
    start_epoch = 1
    if resume and last.exists():
        payload = read_checkpoint(last)
        # with weight averaging the checkpoint's weights are the average; the optimizer's are kept apart
        policy.load_state_dict(payload["train_state"].get("weights", payload["state_dict"]))
        optimizer.load_state_dict(payload["train_state"]["optimizer"])
        if average is not None:
            average.load_state_dict(payload["train_state"]["average"])
        metrics = payload["train_state"]["metrics"]
        start_epoch = payload["train_state"]["epoch"] + 1
    metrics["data"] = class_mix(data.labels, data.weights)  # what the run trains on, per class
    _write_json(out / "config.json", asdict(config))
    assert data.task is not None and data.env_args is not None
    n_params = sum(p.numel() for p in policy.parameters())
    if progress:
        print(f"train {config.policy} ({config.preset}, {n_params / 1e6:.2f}M parameters, {device}, "
              f"{config.precision}) on {len(data)} samples from {len(config.data)} dataset(s), task {data.task}, "
              f"epochs {start_epoch}-{config.epochs}")

    def save(path: Path, train_state: dict[str, Any] | None = None) -> None:
        """A checkpoint holds the weights a rollout runs: the average, where there is one."""
        with average.applied(policy) if average is not None else contextlib.nullcontext():
            save_checkpoint(path, policy, data.task, data.env_args, train_state=train_state)

    for epoch in range(start_epoch, config.epochs + 1):
        t0 = time.time()
        loss = train_epoch(policy, optimizer, data, config, epoch, progress, device, average)
        metrics["epochs"].append({"epoch": epoch, "loss": loss, "seconds": time.time() - t0})
        state = {"optimizer": optimizer.state_dict(), "epoch": epoch, "metrics": metrics}
        if average is not None:
            state["average"] = average.state_dict()
            state["weights"] = {k: v.detach().clone() for k, v in policy.state_dict().items()}
        save(last, state)
        line = f"epoch {epoch}/{config.epochs}: loss {loss:.4f} ({time.time() - t0:.1f} s)"
        if config.eval_every and (epoch % config.eval_every == 0 or epoch == config.epochs):
            from olaf.evaluate import Rollouts, evaluate

            ckpt = out / f"epoch_{epoch}.pt"
            save(ckpt)
            result = evaluate(ckpt, data.task, n=config.eval_n, seed=config.eval_seed, horizon=config.eval_horizon,
                              progress=progress, rollouts=rollouts or Rollouts(config.eval_workers))
            metrics["evals"].append({"epoch": epoch, "success_rate": result.success_rate,
                                     "successes": result.successes, "n": result.n, "seed": config.eval_seed,
                                     "outcomes": [int(e["success"]) for e in result.episodes]})
            metrics.update(_summary(metrics["evals"]))
            state["metrics"] = metrics
            save(last, state)
            line += f"; success {result.successes}/{result.n} = {result.success_rate:.0%}"
        _write_json(out / "metrics.json", metrics)
        if progress:
            tqdm.write(line)
    if not math.isfinite(metrics["epochs"][-1]["loss"]):
        raise OlafError(f"training diverged (loss {metrics['epochs'][-1]['loss']}); lower the learning rate")
    return metrics
