"""How a policy is optimized, apart from what it is: weight averaging, the learning-rate schedule
and gradient clipping, and the named recipes that fix them.

A recipe is a set of :class:`olaf.train.TrainConfig` settings (``ema_decay``, ``lr_schedule``,
``warmup_steps``, ``grad_clip``), and it may scale the schedule it is given (``epochs_scale`` times the
pretraining's epochs, ``lr_scale`` times the policy preset's learning rate) where nothing names those. ``RECIPES``
names them, so an experiment or the page can say which one trains a cell. ``default_recipe`` says
which retrains a policy where nothing names one (``DEFAULT_RECIPE``, or the policy's own in
``POLICY_RECIPES``): every cell, ``make demo``'s and the page's;
``"plain"`` (Adam at a constant learning rate, no averaging, no clipping) is what every result up
to 2026-12-19 was retrained with and what pretraining uses, kept so those results still reproduce:
their configs name it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import torch

from olaf.errors import ConfigError

LR_SCHEDULES = ("constant", "cosine")
COSINE_FLOOR = 0.1  # a cosine schedule ends at this fraction of the base learning rate

RECIPES: dict[str, dict[str, Any]] = {
    "plain": {"ema_decay": 0.0, "lr_schedule": "constant", "warmup_steps": 0, "grad_clip": 0.0},
    # the field's usual stabilizers (diffusion policy's and LeRobot's EMA of the weights, warm-up
    # then cosine decay, gradient-norm clipping)
    "stable": {"ema_decay": 0.999, "lr_schedule": "cosine", "warmup_steps": 200, "grad_clip": 1.0},
    # the stabilizers one at a time (stable lowered the mean by 9-20 points on Can seed 93, 2026-12-19)
    "ema": {"ema_decay": 0.999, "lr_schedule": "constant", "warmup_steps": 0, "grad_clip": 0.0},
    "ema+cosine": {"ema_decay": 0.999, "lr_schedule": "cosine", "warmup_steps": 200, "grad_clip": 0.0},
    # the weight average over twice the pretraining's epochs at three times the policy preset's learning rate
    "ema-long": {"ema_decay": 0.999, "lr_schedule": "constant", "warmup_steps": 0, "grad_clip": 0.0,
                 "epochs_scale": 2, "lr_scale": 3.0},
}
SCALES = {"epochs_scale": 1, "lr_scale": 1.0}  # a recipe's scales of the schedule it is given; these: none


# what every retraining uses unless a config names another. "ema" since 2026-12-20: at its last checkpoint
# its spread over five training seeds met max(5, 1.5 x the rollout floor) on 5 of 6 development cells (Can
# seeds 93 and 95, Square seed 94; BC and OLAF; BC on Can 95 8.5 against 7.5), its means were -1.0 to +7.0
# points from the validation-chosen plain recipe's, and a run costs half as much: no validation rollouts
# (benchmarks/RESULTS.md, "How much does the training seed move a cell?")
DEFAULT_RECIPE = "ema"
DEFAULT_CHECKPOINT = "last"  # the default recipe's checkpoint: the weight average at the end of the schedule
# a policy's own default where it is not DEFAULT_RECIPE. The transformer since 2026-12-22: on the same data of Can
# seed 93 (five training seeds a cell), ema at the task's 20 epochs and the preset's Adam 1e-4 spread 7.4 pooled
# (BC 8.2, beyond its 6.8 bound) at 29% mean; ema-long (40 epochs at 3e-4) 3.7 at 42%, BC +14.0 [+8.2, +19.8] and
# OLAF +11.8 [+5.6, +18.2], at twice the steps (benchmarks/RESULTS.md, the transformer sections)
POLICY_RECIPES: dict[str, str] = {"transformer-gmm": "ema-long"}


def default_recipe(policy: str) -> str:
    """The recipe that retrains ``policy`` where no config names one."""
    return POLICY_RECIPES.get(policy, DEFAULT_RECIPE)


def recipe_settings(name: str) -> dict[str, Any]:
    """The TrainConfig settings of the recipe ``name`` (an unknown name names the known ones)."""
    if name not in RECIPES:
        raise ConfigError(f"unknown training recipe {name!r}; known: {', '.join(RECIPES)}")
    return {k: v for k, v in RECIPES[name].items() if k not in SCALES}


def recipe_scales(name: str) -> dict[str, Any]:
    """How the recipe ``name`` scales the schedule it is given: ``epochs_scale`` (a whole number) and
    ``lr_scale``."""
    recipe_settings(name)
    scales = {k: RECIPES[name].get(k, v) for k, v in SCALES.items()}
    if not isinstance(scales["epochs_scale"], int) or scales["epochs_scale"] < 1:
        raise ConfigError(f"recipe {name!r}: epochs_scale must be a whole number >= 1, got {scales['epochs_scale']!r}")
    return scales


def scaled_lr(lr: float, scale: float) -> float:
    """``lr`` times ``scale``, to 6 significant digits (3 x 1e-4 is 3e-4, not 3.0000000000000003e-4; a
    learning rate with more digits than that loses them)."""
    return float(f"{lr * scale:.6g}")


def check_recipe(ema_decay: float, lr_schedule: str, warmup_steps: int, grad_clip: float) -> None:
    if not 0.0 <= ema_decay < 1.0:
        raise ConfigError(f"ema_decay must be in [0, 1) (0: no averaging), got {ema_decay}")
    if lr_schedule not in LR_SCHEDULES:
        raise ConfigError(f"lr_schedule must be one of {LR_SCHEDULES}, got {lr_schedule!r}")
    if warmup_steps < 0:
        raise ConfigError(f"warmup_steps must be >= 0, got {warmup_steps}")
    if grad_clip < 0:
        raise ConfigError(f"grad_clip must be >= 0 (0: no clipping), got {grad_clip}")


def lr_factor(step: int, total_steps: int, schedule: str, warmup_steps: int) -> float:
    """The learning rate's multiplier before optimizer step ``step`` (0-based) of ``total_steps``:
    a linear warm-up over ``warmup_steps``, then constant or a cosine down to ``COSINE_FLOOR``."""
    if warmup_steps and step < warmup_steps:
        return (step + 1) / warmup_steps
    if schedule == "constant":
        return 1.0
    span = max(1, total_steps - warmup_steps)
    progress = min(1.0, (step - warmup_steps) / span)
    return COSINE_FLOOR + (1.0 - COSINE_FLOOR) * 0.5 * (1.0 + math.cos(math.pi * progress))


class WeightAverage:
    """An exponential moving average of a model's floating-point weights and buffers.

    The decay warms up as ``min(decay, (1 + n) / (10 + n))`` after ``n`` updates, so the first
    steps' random weights do not dominate the average; integer buffers are copied.
    """

    def __init__(self, model: torch.nn.Module, decay: float) -> None:
        self.decay = decay
        self.updates = 0
        self.shadow = {k: v.detach().clone() for k, v in model.state_dict().items()}

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        self.updates += 1
        d = min(self.decay, (1 + self.updates) / (10 + self.updates))
        for key, value in model.state_dict().items():
            shadow = self.shadow[key]
            if value.dtype.is_floating_point:
                shadow.mul_(d).add_(value.detach(), alpha=1.0 - d)
            else:
                shadow.copy_(value)

    @contextmanager
    def applied(self, model: torch.nn.Module) -> Iterator[None]:
        """The model holds the averaged weights inside the block, its own again after it."""
        own = {k: v.detach().clone() for k, v in model.state_dict().items()}
        model.load_state_dict(self.shadow)
        try:
            yield
        finally:
            model.load_state_dict(own)

    def state_dict(self) -> dict[str, Any]:
        return {"decay": self.decay, "updates": self.updates, "shadow": self.shadow}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.decay, self.updates = state["decay"], state["updates"]
        self.shadow = {k: v.clone() for k, v in state["shadow"].items()}
