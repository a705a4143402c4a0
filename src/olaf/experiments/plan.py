"""An experiment's plan: its stages (pretrain, interact, relabel, cell), their keys and dependencies.

Per (task, seed): one pretrain stage; one interaction set per feedback kind and intervention
setting, shared by every method that uses it; one relabeling per distinct relabel settings; one
cell (retrain + evaluate) per method. A stage may start once the stages in its ``deps`` are done.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from olaf.experiments.config import ExperimentConfig, MethodSpec
from olaf.relabel import RelabelConfig

STAGE_KINDS = ("pretrain", "interact", "relabel", "cell")


@dataclass(frozen=True)
class InteractJob:
    """What an interact stage collects."""

    feedback: str
    intervene: bool


@dataclass(frozen=True)
class RelabelJob:
    """What a relabel stage relabels (the interaction set's key) and how (critic resolved)."""

    interactions: str
    settings: RelabelConfig


@dataclass(frozen=True)
class Stage:
    """One job of the plan. ``key`` names it within its (task, seed) folder; ``job`` says what it
    does (None for pretrain, :class:`InteractJob`, :class:`RelabelJob`, or the cell's method)."""

    kind: str
    task: str
    seed: int
    key: str
    job: InteractJob | RelabelJob | MethodSpec | None = field(default=None, hash=False, compare=False)
    deps: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if self.kind not in STAGE_KINDS:
            raise ValueError(f"stage kind must be one of {STAGE_KINDS}, got {self.kind!r}")

    @property
    def label(self) -> str:
        return f"{self.kind} {self.task}/seed{self.seed}/{self.key}"


def interaction_key(method: MethodSpec) -> str:
    return f"interact_{method.feedback}{'_intv' if method.intervene else ''}"


def relabel_key(config: ExperimentConfig, method: MethodSpec) -> str | None:
    settings = config.relabel_settings(method)
    return None if settings is None else f"{interaction_key(method)}__relabel_{settings.key()}"


def data_key(config: ExperimentConfig, method: MethodSpec) -> str:
    """The dataset a method retrains on beside the demos: its relabeling, or its interactions as they are."""
    return relabel_key(config, method) or interaction_key(method)


def plan(config: ExperimentConfig) -> list[Stage]:
    """Every job, in an order that respects dependencies."""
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
                        "interact", task, seed, ikey, InteractJob(method.feedback, method.intervene),
                        (pretrain.label,)))
                    deps = [interact.label]
                    rkey = relabel_key(config, method)
                    if rkey:
                        relabel = relabels.setdefault(rkey, Stage(
                            "relabel", task, seed, rkey, RelabelJob(ikey, config.relabel_settings(method)),
                            (interact.label,)))
                        deps = [relabel.label]
                cells.append(Stage("cell", task, seed, method.slug, method, (pretrain.label, *deps)))
            stages += [pretrain, *interacts.values(), *relabels.values(), *cells]
    return stages
