"""The stages of an experiment, one function per stage kind, dispatched through :data:`STAGES`.

Each takes a :class:`StageContext` and its :class:`~olaf.experiments.plan.Stage`, does the work
into the stage's place in the :class:`~olaf.experiments.layout.Layout` (replacing what a killed
earlier try left there, except training, which resumes) and returns the numbers its
``*.done.json`` marker keeps. :func:`run_stage` is what an executor's worker runs.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from olaf.errors import OlafError
from olaf.evaluate import Rollouts
from olaf.experiments.config import ExperimentConfig, MethodSpec
from olaf.experiments.layout import Layout
from olaf.experiments.plan import InteractJob, RelabelJob, Stage, data_key
from olaf.files import write_json
from olaf.relabel import RelabelConfig
from olaf.seeds import EVAL_SEED_BASE, round_seed, train_seed


class Interrupted(OlafError):
    """The stage was stopped (Ctrl-C / SIGTERM) before it finished; it has no marker."""


@dataclass(frozen=True)
class StageContext:
    """What every stage is run with: the config, the results folder, where rollouts run, progress."""

    config: ExperimentConfig
    layout: Layout
    rollouts: Rollouts
    progress: bool = False


def pretrain_stage(ctx: StageContext, stage: Stage) -> dict[str, Any]:
    from olaf.policies.checkpoint import weights_fingerprint
    from olaf.pretrain import pretrain

    overrides = dict(ctx.config.pretrain) | ({} if ctx.config.demos is None else {"demos": ctx.config.demos})
    metrics = pretrain(stage.task, ctx.layout.pretrain_dir(stage.task, stage.seed), seed=stage.seed,
                       eval_n=ctx.config.pretrain_eval_n, workers=ctx.rollouts.workers, overwrite=True,
                       progress=ctx.progress, **overrides)
    fingerprint = weights_fingerprint(ctx.layout.pretrained_policy(stage.task, stage.seed))
    return {"success_rate": metrics["last_success_rate"], "evals": metrics["evals"],
            "weights_fingerprint": fingerprint}


def collect_interactions(ctx: StageContext, task: str, seed: int, policy: Path, job: InteractJob,
                         out: Path) -> dict[str, Any]:
    from olaf.interact import InteractConfig, interact

    config = InteractConfig(task=task, policy=str(policy), feedback=job.feedback, n=ctx.config.interactions,
                            intervene=job.intervene, k=ctx.config.k, seed=seed,
                            user_options=dict(ctx.config.user))
    summary = interact(config, out, overwrite=True, progress=ctx.progress)
    if summary.interrupted:
        raise Interrupted(f"interaction collection into {out} was stopped after {summary.episodes} episodes")
    return {"episodes": summary.episodes, "stops": summary.stops, "successes": summary.successes,
            "interventions": summary.interventions, "intervention_steps": summary.intervention_steps,
            "mistakes": dict(summary.mistakes)}


def interact_stage(ctx: StageContext, stage: Stage) -> dict[str, Any]:
    assert isinstance(stage.job, InteractJob)
    return collect_interactions(ctx, stage.task, stage.seed, ctx.layout.pretrained_policy(stage.task, stage.seed),
                                stage.job, ctx.layout.dataset(stage.task, stage.seed, stage.key))


def relabel_data(ctx: StageContext, settings: RelabelConfig, source: Path, out: Path) -> dict[str, Any]:
    from olaf.relabel import relabel

    summary = relabel(source, out, settings, overwrite=True, progress=ctx.progress,
                      cache_dir=ctx.layout.critic_cache, options=ctx.config.critic_options_for(settings.critic))
    if summary.interrupted:
        raise Interrupted(f"relabeling into {out} was stopped after {summary.episodes} episodes")
    ledger = summary.ledger
    return {"stops": summary.stops, "relabeled_steps": summary.relabeled_steps,
            "failed_stops": summary.failed_stops, "failed_steps": summary.failed_steps,
            "critic_calls": ledger.calls, "critic_failures": ledger.failures}


def relabel_stage(ctx: StageContext, stage: Stage) -> dict[str, Any]:
    assert isinstance(stage.job, RelabelJob)
    layout = ctx.layout
    return relabel_data(ctx, stage.job.settings, layout.dataset(stage.task, stage.seed, stage.job.interactions),
                        layout.dataset(stage.task, stage.seed, stage.key))


def _train(ctx: StageContext, task: str, seed: int, method: MethodSpec, data: list[str], out: Path,
           init: Path | None) -> dict[str, Any]:
    """Train on ``data`` into ``out`` (resuming what is there); ``seed`` is the training seed."""
    from olaf.train import train

    config = ctx.config.train_config(task, data, seed, method=method, init=init, eval_workers=ctx.rollouts.workers)
    return train(config, out, resume=True, progress=ctx.progress, rollouts=ctx.rollouts)


def _curve(metrics: dict[str, Any], offset: int = 0) -> list[list[float]]:
    return [[e["epoch"] + offset, e["success_rate"]] for e in metrics["evals"]]


def cell_stage(ctx: StageContext, stage: Stage) -> dict[str, Any]:
    """Retrain one method on one (task, seed); with ``rounds`` > 1, collect, relabel and retrain again;
    with ``retrain.train_runs`` > 1, train that many times (one training seed each) and average."""
    method = stage.job
    assert isinstance(method, MethodSpec)
    config, layout = ctx.config, ctx.layout
    folder = layout.cell_dir(stage.task, stage.seed, method.slug)
    folder.mkdir(parents=True, exist_ok=True)
    demos = str(layout.demos(stage.task, stage.seed))
    pretrained = layout.pretrained_policy(stage.task, stage.seed)
    init = pretrained if config.retrain.init == "pretrained" else None
    if config.rounds == 1:
        data = [demos, str(layout.dataset(stage.task, stage.seed, data_key(config, method)))]
        if config.retrain.train_runs > 1 or config.selection(method) == "last":
            return _runs_cell(ctx, stage, method, data, init)
        metrics = _train(ctx, stage.task, stage.seed, method, data, folder, init)
        rounds = [{"round": 1, "best_success_rate": metrics["best_success_rate"], "best_epoch": metrics["best_epoch"]}]
        curve = _curve(metrics)
    else:
        data, policy, rounds, curve = [demos], pretrained, [], []
        for r in range(1, config.rounds + 1):
            # from scratch every round, or fine-tuning the latest policy
            start = None if init is None else policy
            metrics, data, policy = _round(ctx, stage, method, r, data, policy, start)
            epochs = metrics["epochs"][-1]["epoch"]
            curve += _curve(metrics, offset=(r - 1) * epochs)
            entry = {"round": r, "best_success_rate": metrics["best_success_rate"], "best_epoch": metrics["best_epoch"]}
            if config.retrain.select == "validation":  # every round scored on the same test rollouts
                round_dir = layout.round_dir(stage.task, stage.seed, method.slug, r)
                entry |= _cached_test(ctx, stage, metrics, round_dir / "train", round_dir)
            rounds.append(entry)
    if not metrics.get("evals"):
        raise OlafError(f"{stage.label}: training ran no evaluation")
    result = {"task": stage.task, "seed": stage.seed, "method": method.name,
              "best_success_rate": metrics["best_success_rate"], "best_epoch": metrics["best_epoch"],
              "last_success_rate": metrics["last_success_rate"], "curve": curve, "rounds": rounds,
              "final_loss": float(np.round(metrics["epochs"][-1]["loss"], 4)),
              "rollouts": ctx.rollouts.describe(), "data": metrics["data"]}
    if config.selection(method) == "validation":
        if config.rounds == 1:
            result.update(_test(ctx, stage, metrics, folder))
        else:  # the cell's score is its last round's
            last = rounds[-1]
            result.update({k: last[k] for k in ("selected_epoch", "validation_success_rate", "test_success_rate",
                                                "test_seed", "test_outcomes")})
    return result


def _runs_cell(ctx: StageContext, stage: Stage, method: MethodSpec, data: list[str],
               init: Path | None) -> dict[str, Any]:
    """A cell of several training runs on the same data, run ``j`` with training seed
    :func:`~olaf.seeds.train_seed` ``(seed, j)``: each chooses its checkpoint on the validation
    rollouts and is scored on the shared test rollouts (kept in its folder, so a resumed cell
    rolls out none twice). The cell's numbers are the runs' means; ``test_outcomes`` is each test
    rollout's success averaged over the runs, and ``train_runs`` keeps every run's own."""
    last = ctx.config.selection(method) == "last"
    runs = []
    for run in range(ctx.config.retrain.train_runs):
        out = ctx.layout.train_run_dir(stage.task, stage.seed, method.slug, run)
        seed = train_seed(stage.seed, run)
        metrics = _train(ctx, stage.task, seed, method, data, out, init)
        if last:  # no validation: the run's only score is its last checkpoint's on the test rollouts
            test = _cached_test(ctx, stage, metrics, out, out, last=True)
            metrics = {**metrics, "best_success_rate": test["test_success_rate"], "best_epoch": test["selected_epoch"],
                       "last_success_rate": test["test_success_rate"],
                       "evals": [{"epoch": test["selected_epoch"], "success_rate": test["test_success_rate"]}]}
        elif not metrics.get("evals"):
            raise OlafError(f"{stage.label}: training run {run} ran no evaluation")
        else:
            test = _cached_test(ctx, stage, metrics, out, out)
        runs.append({"run": run, "train_seed": seed, "best_success_rate": metrics["best_success_rate"],
                     "best_epoch": metrics["best_epoch"], "last_success_rate": metrics["last_success_rate"],
                     "final_loss": float(np.round(metrics["epochs"][-1]["loss"], 4)), "curve": _curve(metrics),
                     "data": metrics["data"], **test})
    length = min(len(r["curve"]) for r in runs)
    curve = [[runs[0]["curve"][i][0], float(np.mean([r["curve"][i][1] for r in runs]))] for i in range(length)]
    keys = ("best_success_rate", "last_success_rate", "final_loss", "test_success_rate")
    mean = {key: float(np.mean([r[key] for r in runs])) for key in keys}
    if not last:  # "last" runs choose nothing on validation rollouts: the cell has no validation score
        mean["validation_success_rate"] = float(np.mean([r["validation_success_rate"] for r in runs]))
    return {"task": stage.task, "seed": stage.seed, "method": method.name, **mean,
            "best_epoch": runs[0]["best_epoch"], "curve": curve,
            "rounds": [{"round": 1, "best_success_rate": mean["best_success_rate"],
                        "best_epoch": runs[0]["best_epoch"]}],
            "rollouts": ctx.rollouts.describe(), "data": runs[0]["data"], "selected_epoch": runs[0]["selected_epoch"],
            "test_seed": EVAL_SEED_BASE,
            "test_outcomes": np.mean([r["test_outcomes"] for r in runs], axis=0).round(6).tolist(),
            "train_runs": [{k: v for k, v in r.items() if k not in ("curve", "data")} for r in runs]}


def _cached_test(ctx: StageContext, stage: Stage, metrics: dict[str, Any], run: Path, folder: Path,
                 last: bool = False) -> dict[str, Any]:
    """A training run's chosen checkpoint (validation's, or with ``last`` the run's last) on the test
    rollouts, kept in ``folder``'s ``test.done.json`` so that a resumed cell does not roll them out again."""
    marker = folder / "test.done.json"
    epoch = metrics["epochs"][-1]["epoch"] if last else metrics["best_epoch"]
    if marker.exists():
        saved = json.loads(marker.read_text())
        if saved.get("selected_epoch") == epoch and ("validation_success_rate" in saved) != last:
            return saved
    result = _test(ctx, stage, metrics, run, last=last)
    write_json(marker, result)
    return result


def _test(ctx: StageContext, stage: Stage, metrics: dict[str, Any], run: Path, last: bool = False) -> dict[str, Any]:
    """The checkpoint validation chose (or, with ``last``, the run's last checkpoint), scored once on
    the test rollouts every method shares."""
    from olaf.evaluate import evaluate

    if last:
        epoch, chosen = metrics["epochs"][-1]["epoch"], run / "last.pt"
    else:
        epoch, chosen = metrics["best_epoch"], run / f"epoch_{metrics['best_epoch']}.pt"
    if not chosen.exists():
        raise OlafError(f"{chosen} is missing (evaluations: {[e['epoch'] for e in metrics['evals']]})")
    result = evaluate(chosen, stage.task, n=ctx.config.retrain.test_n, seed=EVAL_SEED_BASE, progress=ctx.progress,
                      rollouts=ctx.rollouts)
    out = {"selected_epoch": epoch, "test_success_rate": result.success_rate, "test_seed": EVAL_SEED_BASE,
           "test_outcomes": [int(e["success"]) for e in result.episodes]}
    if not last:
        out["validation_success_rate"] = metrics["best_success_rate"]
    return out


def _round(ctx: StageContext, stage: Stage, method: MethodSpec, r: int, data: list[str], policy: Path,
           init: Path | None) -> tuple[dict[str, Any], list[str], Path]:
    """One round of multi-round OLAF: interactions with the latest policy, relabeling, retraining on
    demos + every round's data. Each step keeps a marker in the round's folder."""
    folder = ctx.layout.round_dir(stage.task, stage.seed, method.slug, r)
    folder.mkdir(parents=True, exist_ok=True)
    interactions = folder / "interactions.hdf5"
    if not (folder / "interactions.done.json").exists():
        result = collect_interactions(ctx, stage.task, round_seed(stage.seed, r), policy,
                                      InteractJob(method.feedback, method.intervene), interactions)
        write_json(folder / "interactions.done.json", result)
    new = interactions
    settings = ctx.config.relabel_settings(method)
    if settings is not None:
        new = folder / "relabeled.hdf5"
        if not (folder / "relabeled.done.json").exists():
            write_json(folder / "relabeled.done.json", relabel_data(ctx, settings, interactions, new))
    data = [*data, str(new)]
    metrics = _train(ctx, stage.task, stage.seed, method, data, folder / "train", init)
    best = folder / "train" / f"epoch_{metrics['best_epoch']}.pt"
    if not best.exists():
        raise OlafError(f"{best} is missing (evaluations: {metrics.get('evals')})")
    return metrics, data, best


STAGES: dict[str, Callable[[StageContext, Stage], dict[str, Any]]] = {
    "pretrain": pretrain_stage,
    "interact": interact_stage,
    "relabel": relabel_stage,
    "cell": cell_stage,
}


def run_stage(config_dict: dict[str, Any], out: str, stage: Stage, progress: bool = False,
              rollouts: Rollouts | None = None) -> dict[str, Any]:
    """Run one stage unless its marker exists; returns what its marker holds. Runs in a worker."""
    ctx = StageContext(ExperimentConfig.from_dict(config_dict), Layout(Path(out)), rollouts or Rollouts(), progress)
    done = ctx.layout.read_done(stage)
    if done is not None:
        return {**done, "skipped": True}
    ctx.layout.seed_dir(stage.task, stage.seed).mkdir(parents=True, exist_ok=True)
    start = time.time()
    result = {"stage": stage.label, "seconds": 0.0, **STAGES[stage.kind](ctx, stage)}
    result["seconds"] = time.time() - start
    result["finished_at"] = time.time()  # the report tells a stage run here from one copied in by it
    write_json(ctx.layout.done(stage), result)
    return result
