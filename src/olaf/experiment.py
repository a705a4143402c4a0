"""Experiments: a grid of task x method x seed, run the way the paper runs it, resumable.

For each (task, seed): pretrain on M demos (demo seeds differ per seed) and evaluate the
pretrained policy; collect N interaction episodes with the simulated user, one set per feedback
kind and intervention setting, shared by every method that uses it; relabel them with each
critic setting a method asks for. Then each (task, seed, method) cell retrains on demos + its
data under its weighting scheme, evaluating every ``eval_every`` epochs; a cell's score is its
best success over checkpoints (the paper's protocol), reported as mean +/- std over seeds.

The results folder holds ``config.json``, every stage's outputs with a ``*.done.json`` marker
(a stage with a marker is never recomputed; one without is redone from scratch, except training,
which resumes from its ``last.pt``), ``results.json``, ``results.md`` (tables in the paper's
format) and ``curves_<task>.png``. Stages run as jobs on an executor (olaf.executors): local
processes by default, or a Ray cluster.
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from olaf.config import strict_from_dict
from olaf.critic import CRITICS
from olaf.critic.proposals import Proposal, check_proposal
from olaf.envs import TASKS
from olaf.errors import OlafError
from olaf.files import atomic_write
from olaf.policies.weighting import check_scheme
from olaf.relabel import MODES
from olaf.users.base import FEEDBACK_KINDS

INITS = ("scratch", "pretrained")


@dataclass
class RelabelSpec:
    """How a method's pre-intervention steps are relabeled (olaf.relabel.RelabelConfig's knobs)."""

    critic: str | None = None  # None: the experiment's critic
    proposal: str = "onedim+original"
    scale: float = 0.2
    mode: str = "basic"
    protocol: str = "cot+summary"
    feedback: bool = True  # False: the no-feedback ablation
    k: int | None = None
    temperature: float = 0.5

    def __post_init__(self) -> None:
        if self.critic is not None and self.critic not in CRITICS:
            raise ValueError(f"relabel.critic must be one of {CRITICS}, got {self.critic!r}")
        check_proposal(self.proposal)
        if self.mode not in MODES:
            raise ValueError(f"relabel.mode must be one of {MODES}, got {self.mode!r}")
        if not self.scale > 0:
            raise ValueError(f"relabel.scale must be > 0, got {self.scale}")


@dataclass
class MethodSpec:
    """One row of a table: which interaction data, whether it is relabeled, how it is weighted."""

    name: str
    scheme: str = "uniform"
    scheme_options: dict[str, float] = field(default_factory=dict)
    feedback: str = "long"  # the simulated user's feedback kind in the interactions
    intervene: bool = False  # the user takes over after stopping (Table II)
    relabel: RelabelSpec | None = None

    def __post_init__(self) -> None:
        if not self.name.strip():
            raise ValueError("a method needs a name")
        check_scheme(self.scheme)
        if self.feedback not in FEEDBACK_KINDS:
            raise ValueError(f"method {self.name!r}: feedback must be one of {FEEDBACK_KINDS}, got {self.feedback!r}")
        if isinstance(self.relabel, dict):
            self.relabel = strict_from_dict(RelabelSpec, self.relabel)

    @property
    def slug(self) -> str:
        return slug(self.name)


@dataclass
class RetrainSpec:
    epochs: int | None = None  # None: the task's pretraining schedule
    steps_per_epoch: int | None = None
    eval_every: int = 10
    eval_n: int = 50
    init: str = "scratch"  # or "pretrained": fine-tune the pretrained policy

    def __post_init__(self) -> None:
        if self.init not in INITS:
            raise ValueError(f"retrain.init must be one of {INITS}, got {self.init!r}")
        for name in ("eval_every", "eval_n"):
            if getattr(self, name) < 1:
                raise ValueError(f"retrain.{name} must be >= 1, got {getattr(self, name)}")


@dataclass
class ExperimentConfig:
    name: str
    tasks: list[str]
    methods: list[MethodSpec]
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    description: str = ""
    critic: str = "embedded"
    critic_options: dict[str, Any] = field(default_factory=dict)
    demos: int | None = None  # M; None: the task's calibrated default
    interactions: int = 100  # N per (task, seed, feedback kind)
    k: int = 15
    rounds: int = 1  # >1: collect again with each method's updated policy
    pretrain_eval_n: int = 50
    retrain: RetrainSpec = field(default_factory=RetrainSpec)

    def __post_init__(self) -> None:
        if not self.tasks:
            raise ValueError("tasks must name at least one task")
        for task in self.tasks:
            TASKS.check(task)
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds must be distinct and non-empty, got {self.seeds}")
        if self.critic not in CRITICS:
            raise ValueError(f"critic must be one of {CRITICS}, got {self.critic!r}")
        self.methods = [strict_from_dict(MethodSpec, m) if isinstance(m, dict) else m for m in self.methods]
        if isinstance(self.retrain, dict):
            self.retrain = strict_from_dict(RetrainSpec, self.retrain)
        if not self.methods:
            raise ValueError("methods must list at least one method")
        slugs = [m.slug for m in self.methods]
        if len(set(slugs)) != len(slugs):
            raise ValueError(f"method names must be distinct, got {[m.name for m in self.methods]}")
        for name in ("interactions", "k", "rounds", "pretrain_eval_n"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for method in self.methods:
            spec = method.relabel
            if spec is not None and (spec.critic or self.critic) != "openai" and not Proposal(spec.proposal).chooses:
                raise ValueError(f"method {method.name!r}: proposal {spec.proposal!r} needs an LLM that writes "
                                 f"actions; set critic to 'openai' (the {spec.critic or self.critic} critic "
                                 "chooses among one-dimensional moves)")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExperimentConfig:
        return strict_from_dict(cls, data)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


PRESETS = ("table1", "table2", "table4", "table5", "demo", "tiny")


def load_config(source: str, overrides: dict[str, Any] | None = None) -> ExperimentConfig:
    """A preset by name (``table1``...) or a JSON file; ``overrides`` replace top-level keys."""
    if source in PRESETS:
        text = resources.files("olaf").joinpath("presets", f"{source}.json").read_text()
        where = f"preset {source}"
    else:
        path = Path(source)
        if not path.is_file():
            raise OlafError(f"{source}: no such config file, and not a preset (presets: {', '.join(PRESETS)})")
        text, where = path.read_text(), str(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise OlafError(f"{where}: not valid JSON ({exc})") from None
    data.update(overrides or {})
    try:
        return ExperimentConfig.from_dict(data)
    except (ValueError, TypeError, OlafError) as exc:
        raise OlafError(f"{where}: {exc}") from None


# ---------------------------------------------------------------- the plan: stages and cells


@dataclass(frozen=True)
class Stage:
    """One job of the plan; ``kind`` is pretrain, interact, relabel or cell; it may start once
    the stages named in ``deps`` (labels) have finished."""

    kind: str
    task: str
    seed: int
    key: str  # the stage's name within its (task, seed) folder
    spec: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    deps: tuple[str, ...] = field(default=(), compare=False)

    @property
    def label(self) -> str:
        return f"{self.kind} {self.task}/seed{self.seed}/{self.key}"


def interaction_key(method: MethodSpec) -> str:
    return f"interact_{method.feedback}{'_intv' if method.intervene else ''}"


def relabel_key(config: ExperimentConfig, method: MethodSpec) -> str | None:
    spec = method.relabel
    if spec is None:
        return None
    parts = [spec.critic or config.critic, spec.proposal.replace("+", "_"), spec.mode, f"s{spec.scale:g}"]
    if not spec.feedback:
        parts.append("nofb")
    if spec.k is not None:
        parts.append(f"k{spec.k}")
    if spec.protocol != "cot+summary":
        parts.append(spec.protocol)
    if spec.temperature != 0.5:
        parts.append(f"t{spec.temperature:g}")
    return f"{interaction_key(method)}__relabel_{'_'.join(parts)}"


def plan(config: ExperimentConfig) -> list[Stage]:
    """Every job, in an order that respects dependencies: per (task, seed) a pretrain stage, the
    interaction sets and relabelings its methods share, and one cell per method."""
    stages: list[Stage] = []
    for task in config.tasks:
        for seed in config.seeds:
            pretrain = Stage("pretrain", task, seed, "pretrain")
            interacts: dict[str, Stage] = {}
            relabels: dict[str, Stage] = {}
            cells = []
            for method in config.methods:
                deps = [pretrain.label]
                if config.rounds == 1:  # multi-round cells collect their own data
                    ikey = interaction_key(method)
                    interact = interacts.setdefault(ikey, Stage(
                        "interact", task, seed, ikey, {"feedback": method.feedback, "intervene": method.intervene},
                        (pretrain.label,)))
                    deps = [interact.label]
                    rkey = relabel_key(config, method)
                    if rkey:
                        relabel = relabels.setdefault(rkey, Stage(
                            "relabel", task, seed, rkey, {"interactions": ikey, **asdict(method.relabel)},
                            (interact.label,)))
                        deps = [relabel.label]
                cells.append(Stage("cell", task, seed, method.slug, {"method": asdict(method)},
                                   (pretrain.label, *deps)))
            stages += [pretrain, *interacts.values(), *relabels.values(), *cells]
    return stages


def stage_dir(out: Path, stage: Stage) -> Path:
    return out / stage.task / f"seed{stage.seed}"


def done_path(out: Path, stage: Stage) -> Path:
    return stage_dir(out, stage) / f"{stage.key}.done.json"


def read_done(out: Path, stage: Stage) -> dict[str, Any] | None:
    path = done_path(out, stage)
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return None  # a marker is written atomically; a broken one means redo the stage


def write_json(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=str))


def save_config(config: ExperimentConfig, out: Path) -> None:
    """Write ``config.json``; a folder that has one must hold the same config (else start over elsewhere)."""
    path = out / "config.json"
    current = json.loads(json.dumps(config.to_dict()))  # as JSON reads it back (tuples become lists)
    if path.exists():
        saved = json.loads(path.read_text())
        if saved != current:
            changed = sorted(k for k in set(saved) | set(current) if saved.get(k) != current.get(k))
            raise OlafError(f"{path} holds a different experiment (keys {changed} differ); use another --out "
                            "or pass --overwrite to start over")
    write_json(path, current)


# ---------------------------------------------------------------- running one stage


def run_stage(config_dict: dict[str, Any], out: str, stage: Stage, progress: bool = False) -> dict[str, Any]:
    """Run one stage unless its marker exists; returns what its marker holds. Runs in a worker."""
    from olaf import stages

    config = ExperimentConfig.from_dict(config_dict)
    root = Path(out)
    done = read_done(root, stage)
    if done is not None:
        return {**done, "skipped": True}
    start = time.time()
    result = getattr(stages, stage.kind)(config, root, stage, progress)
    result = {"stage": stage.label, "seconds": time.time() - start, **result}
    write_json(done_path(root, stage), result)
    return result


def run_experiment(config: ExperimentConfig, out: str | Path, executor: str = "local", workers: int = 2,
                   address: str | None = None, overwrite: bool = False, progress: bool = True) -> dict[str, Any]:
    """Run (or resume) the whole grid in ``out``; returns the aggregated results."""
    import shutil

    from olaf.executors import make_executor
    from olaf.report import write_report

    out = Path(out)
    if overwrite and out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    save_config(config, out)
    start = time.time()
    jobs = plan(config)
    if progress:
        cells = sum(job.kind == "cell" for job in jobs)
        print(f"experiment {config.name}: {len(config.tasks)} task(s) x {len(config.methods)} method(s) x "
              f"{len(config.seeds)} seed(s) = {cells} cells, {len(jobs)} jobs, on {executor} ({workers} workers)")
    try:
        with make_executor(executor, workers=workers, address=address) as pool:
            pool.run(run_stage, config.to_dict(), str(out), jobs, progress=progress)
    finally:  # tables of whatever has finished, also after a failure or Ctrl-C
        results = write_report(config, out, wall_seconds=time.time() - start)
    return results
