"""The stages of an experiment (olaf.experiment), one function per stage kind.

Each takes the experiment config, the results folder and its :class:`~olaf.experiment.Stage`,
does the work into the stage's folder (replacing what a killed earlier try left there, except
training, which resumes) and returns the numbers its ``*.done.json`` marker keeps.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from olaf.errors import OlafError
from olaf.evaluate import rollout_backend
from olaf.experiment import (
    ExperimentConfig,
    MethodSpec,
    RelabelSpec,
    Stage,
    interaction_key,
    relabel_key,
    stage_dir,
    write_json,
)

EVAL_WORKERS = 1  # rollout chunks per evaluation inside a cell; executors may raise it (Ray fans them out)


class Interrupted(OlafError):
    """The stage was stopped (Ctrl-C / SIGTERM) before it finished; it has no marker."""


def _folder(root: Path, stage: Stage) -> Path:
    folder = stage_dir(root, stage)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def pretrained_policy(root: Path, task: str, seed: int) -> Path:
    return root / task / f"seed{seed}" / "pretrain" / "policy"


def demos_path(root: Path, task: str, seed: int) -> Path:
    return root / task / f"seed{seed}" / "pretrain" / "demos.hdf5"


def pretrain(config: ExperimentConfig, root: Path, stage: Stage, progress: bool) -> dict[str, Any]:
    from olaf.pretrain import pretrain as run_pretrain

    overrides = {} if config.demos is None else {"demos": config.demos}
    metrics = run_pretrain(stage.task, _folder(root, stage) / "pretrain", seed=stage.seed,
                           eval_n=config.pretrain_eval_n, workers=EVAL_WORKERS, overwrite=True,
                           progress=progress, **overrides)
    return {"success_rate": metrics["last_success_rate"], "evals": metrics["evals"]}


def collect(config: ExperimentConfig, task: str, seed: int, policy: Path, feedback: str, intervene: bool,
            out: Path, progress: bool) -> dict[str, Any]:
    from olaf.interact import InteractConfig, interact

    summary = interact(InteractConfig(task=task, policy=str(policy), feedback=feedback, n=config.interactions,
                                      intervene=intervene, k=config.k, seed=seed), out, overwrite=True,
                       progress=progress)
    if summary.interrupted:
        raise Interrupted(f"interaction collection into {out} was stopped after {summary.episodes} episodes")
    return {"episodes": summary.episodes, "stops": summary.stops, "successes": summary.successes,
            "interventions": summary.interventions, "intervention_steps": summary.intervention_steps,
            "mistakes": dict(summary.mistakes)}


def interact(config: ExperimentConfig, root: Path, stage: Stage, progress: bool) -> dict[str, Any]:
    return collect(config, stage.task, stage.seed, pretrained_policy(root, stage.task, stage.seed),
                   stage.spec["feedback"], stage.spec["intervene"], _folder(root, stage) / f"{stage.key}.hdf5",
                   progress)


def relabel_data(config: ExperimentConfig, root: Path, spec: RelabelSpec, source: Path, out: Path,
                 progress: bool) -> dict[str, Any]:
    from olaf.relabel import RelabelConfig, relabel

    critic = spec.critic or config.critic
    options = config.critic_options if critic == "openai" else {}
    summary = relabel(source, out, RelabelConfig(critic=critic, proposal=spec.proposal, scale=spec.scale,
                                                 mode=spec.mode, protocol=spec.protocol, feedback=spec.feedback,
                                                 k=spec.k, temperature=spec.temperature,
                                                 cache_dir=str(root / "critic_cache"), options=options),
                      overwrite=True, progress=progress)
    if summary.interrupted:
        raise Interrupted(f"relabeling into {out} was stopped after {summary.episodes} episodes")
    ledger = summary.ledger
    return {"stops": summary.stops, "relabeled_steps": summary.relabeled_steps,
            "failed_stops": summary.failed_stops, "failed_steps": summary.failed_steps,
            "critic_calls": ledger.calls, "critic_failures": ledger.failures}


def relabel(config: ExperimentConfig, root: Path, stage: Stage, progress: bool) -> dict[str, Any]:
    spec = RelabelSpec(**{k: v for k, v in stage.spec.items() if k != "interactions"})
    folder = _folder(root, stage)
    return relabel_data(config, root, spec, folder / f"{stage.spec['interactions']}.hdf5",
                        folder / f"{stage.key}.hdf5", progress)


def _train(config: ExperimentConfig, task: str, seed: int, method: MethodSpec, data: list[str],
           out: Path, init: Path | None, progress: bool) -> dict[str, Any]:
    from olaf.pretrain import pretrain_defaults
    from olaf.train import TrainConfig, train

    settings = pretrain_defaults(task)
    retrain = config.retrain
    train_config = TrainConfig(
        data=data, policy=settings.policy, preset=settings.preset, seed=seed,
        epochs=retrain.epochs or settings.epochs, steps_per_epoch=retrain.steps_per_epoch or settings.steps_per_epoch,
        eval_every=retrain.eval_every, eval_n=retrain.eval_n, eval_workers=EVAL_WORKERS,
        scheme=method.scheme, scheme_options=method.scheme_options, init=str(init) if init else None)
    return train(train_config, out, resume=True, progress=progress)


def _method_data(config: ExperimentConfig, root: Path, stage: Stage, method: MethodSpec) -> str:
    folder = stage_dir(root, stage)
    key = relabel_key(config, method) or interaction_key(method)
    return str(folder / f"{key}.hdf5")


def _curve(metrics: dict[str, Any], offset: int = 0) -> list[list[float]]:
    return [[e["epoch"] + offset, e["success_rate"]] for e in metrics["evals"]]


def cell(config: ExperimentConfig, root: Path, stage: Stage, progress: bool) -> dict[str, Any]:
    """Retrain one method on one (task, seed); with ``rounds`` > 1, collect, relabel and retrain again."""
    method = MethodSpec(**stage.spec["method"])
    folder = _folder(root, stage) / method.slug
    demos = str(demos_path(root, stage.task, stage.seed))
    pretrained = pretrained_policy(root, stage.task, stage.seed)
    init = pretrained if config.retrain.init == "pretrained" else None
    if config.rounds == 1:
        data = [demos, _method_data(config, root, stage, method)]
        metrics = _train(config, stage.task, stage.seed, method, data, folder, init, progress)
        rounds = [{"round": 1, "best_success_rate": metrics["best_success_rate"], "best_epoch": metrics["best_epoch"]}]
        curve = _curve(metrics)
    else:
        data, policy, rounds, curve = [demos], pretrained, [], []
        for r in range(1, config.rounds + 1):
            # from scratch every round, or fine-tuning the latest policy
            start = None if init is None else policy
            metrics, data, policy = _round(config, root, stage, method, folder / f"round{r}", r, data, policy,
                                           start, progress)
            epochs = metrics["epochs"][-1]["epoch"]
            curve += _curve(metrics, offset=(r - 1) * epochs)
            rounds.append({"round": r, "best_success_rate": metrics["best_success_rate"],
                           "best_epoch": metrics["best_epoch"]})
    if not metrics.get("evals"):
        raise OlafError(f"{stage.label}: training ran no evaluation")
    return {"task": stage.task, "seed": stage.seed, "method": method.name,
            "best_success_rate": metrics["best_success_rate"], "best_epoch": metrics["best_epoch"],
            "last_success_rate": metrics["last_success_rate"], "curve": curve, "rounds": rounds,
            "final_loss": float(np.round(metrics["epochs"][-1]["loss"], 4)),
            "rollouts": f"{rollout_backend()} x{EVAL_WORKERS}",
            "data": metrics["data"]}


def _round(config: ExperimentConfig, root: Path, stage: Stage, method: MethodSpec, folder: Path, r: int,
           data: list[str], policy: Path, init: Path | None, progress: bool):
    """One round of multi-round OLAF: interactions with the latest policy, relabeling, retraining on
    demos + every round's data. Each step keeps a marker in the round's folder."""
    folder.mkdir(parents=True, exist_ok=True)
    interactions = folder / "interactions.hdf5"
    if not (folder / "interactions.done.json").exists():
        result = collect(config, stage.task, stage.seed * 100 + r, policy, method.feedback, method.intervene,
                         interactions, progress)
        write_json(folder / "interactions.done.json", result)
    new = interactions
    if method.relabel is not None:
        new = folder / "relabeled.hdf5"
        if not (folder / "relabeled.done.json").exists():
            write_json(folder / "relabeled.done.json",
                       relabel_data(config, root, method.relabel, interactions, new, progress))
    data = [*data, str(new)]
    metrics = _train(config, stage.task, stage.seed, method, data, folder / "train", init, progress)
    best = folder / "train" / f"epoch_{metrics['best_epoch']}.pt"
    if not best.exists():
        raise OlafError(f"{best} is missing (evaluations: {metrics.get('evals')})")
    return metrics, data, best
