"""Retraining after interaction: one rule for how a policy is retrained on demos + interaction
data, shared by the experiment stages and the page's relabel -> retrain -> evaluate button.

The policy and schedule are the task's pretraining ones (``PretrainDefaults``, with an experiment's
own ``pretrain`` replacements), or, with ``like``, the architecture and settings of an existing
checkpoint (the page retrains the policy the person taught). Anything given explicitly (``policy``
and ``preset``, ``epochs``, ``steps_per_epoch``) overrides them. The recipe (by default the retrained
policy's own, :func:`olaf.policies.recipe.default_recipe`) may scale the epochs and the learning rate
that are not given.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

from olaf.envs import pretrain_defaults
from olaf.policies import POLICY_CONFIGS
from olaf.policies.recipe import SCALES, default_recipe, recipe_scales, recipe_settings, scaled_lr
from olaf.seeds import EVAL_SEED_BASE
from olaf.train import TrainConfig


def retrain_config(task: str, data: list[str], *, seed: int = 0, like: str | Path | None = None,
                   epochs: int | None = None, steps_per_epoch: int | None = None, eval_every: int = 0,
                   eval_n: int = 50, eval_seed: int = EVAL_SEED_BASE, eval_workers: int = 1, scheme: str = "uniform",
                   scheme_options: dict[str, float] | None = None, init: str | Path | None = None,
                   allow_incomplete: bool = False, device: str = "auto",
                   recipe: str | None = None, pretrain: dict[str, Any] | None = None,
                   policy: str | None = None, preset: str | None = None,
                   policy_settings: dict[str, Any] | None = None) -> TrainConfig:
    """The training config for retraining on ``data`` (demos first, then interaction datasets), optimized
    with the named ``recipe`` (olaf.policies.recipe.RECIPES; None: the retrained policy's default). A
    recipe that scales the schedule scales, for a run from scratch, the pretraining's epochs unless
    ``epochs`` is given and the preset's learning rate unless ``policy_settings`` names ``lr`` (with
    ``like``, the preset's, not the checkpoint's). ``pretrain`` replaces the task's
    pretraining settings as an experiment's ``pretrain`` does; ``policy`` retrains another architecture
    than the pretrained one (or than ``like``'s), at ``preset``, by default the pretraining's (the
    task's, or ``pretrain``'s); ``preset`` alone keeps the architecture and drops its other settings;
    ``policy_settings`` replaces single policy settings (e.g. the learning rate) on top of all that."""
    settings = pretrain_defaults(task, **(pretrain or {}))
    if like is not None:
        from olaf.policies.checkpoint import load_policy

        model, _ = load_policy(like)
        policy_name, preset_name, overrides = model.name, "cpu", asdict(model.config)
    else:
        policy_name, preset_name, overrides = settings.policy, settings.preset, {}
    if policy is not None and policy != policy_name:  # another architecture: none of the other's settings
        policy_name, preset_name, overrides = policy, settings.preset, {}
    if preset is not None:
        preset_name, overrides = preset, {}
    recipe = recipe or default_recipe(policy_name)
    # a recipe's scales apply to a run from scratch, to the pretraining's epochs and the preset's learning
    # rate (never a checkpoint's: a policy retrained like one retrained so would scale again), not to a
    # fine-tuning (init) nor to what is named
    scales = recipe_scales(recipe) if init is None else dict(SCALES)
    if scales["lr_scale"] != 1.0 and "lr" not in (policy_settings or {}):
        lr = POLICY_CONFIGS.load(policy_name).preset(preset_name).lr
        overrides = {**overrides, "lr": scaled_lr(lr, scales["lr_scale"])}
    overrides = {**overrides, **(policy_settings or {})}
    return TrainConfig(data=[str(d) for d in data], policy=policy_name, preset=preset_name, policy_overrides=overrides,
                       seed=seed, epochs=epochs or settings.epochs * scales["epochs_scale"],
                       steps_per_epoch=steps_per_epoch or settings.steps_per_epoch, eval_every=eval_every,
                       eval_n=eval_n, eval_seed=eval_seed, eval_workers=eval_workers, scheme=scheme,
                       scheme_options=dict(scheme_options or {}), init=None if init is None else str(init),
                       allow_incomplete=allow_incomplete, device=device, **recipe_settings(recipe))
