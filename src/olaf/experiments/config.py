"""An experiment's config: the grid (tasks x methods x seeds) and how each stage is run.

A method (a table row) names its interaction data (feedback kind, intervention), whether and how
it is relabeled (:class:`olaf.relabel.RelabelConfig`, the same settings ``olaf relabel`` takes)
and its weighting scheme. Configs are JSON: presets ship in ``olaf/presets``; unknown keys are
errors.
"""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from olaf.config import strict_from_dict
from olaf.critic import CRITICS, DEFAULT_CRITIC, TRAITS, critic_traits
from olaf.critic.proposals import Proposal
from olaf.data.interactions import DEFAULT_K
from olaf.envs import TASKS
from olaf.envs.base import PretrainDefaults
from olaf.errors import ConfigError, OlafError
from olaf.experiments.paper import check_paper_row
from olaf.policies import POLICY_CONFIGS
from olaf.policies.recipe import default_recipe, recipe_settings
from olaf.policies.weighting import check_scheme
from olaf.relabel import RelabelConfig
from olaf.seeds import check_pipeline_seed
from olaf.users.base import FEEDBACK_KINDS

if TYPE_CHECKING:
    from olaf.train import TrainConfig

INITS = ("scratch", "pretrained")
SELECTIONS = ("best", "validation", "last")
# "validation" and "last" score every cell on the shared test rollouts; a method may pick either
SCORED = ("validation", "last")
PRESETS = ("table1", "table2", "table4", "table5", "demo", "tiny")


def slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


@dataclass
class MethodSpec:
    """One row of a table: which interaction data, whether it is relabeled, how it is weighted."""

    name: str
    scheme: str = "uniform"
    scheme_options: dict[str, float] = field(default_factory=dict)
    feedback: str = "long"  # the simulated user's feedback kind in the interactions
    intervene: bool = False  # the user takes over after stopping (Table II)
    relabel: RelabelConfig | None = None  # its critic None: the experiment's critic
    # how its cells are optimized (olaf.policies.recipe); None: retrain.recipe, else the policy's default
    recipe: str | None = None
    # how its checkpoint is chosen ("validation" or "last", where retrain.select is one of them); None:
    # retrain.select
    select: str | None = None
    # the paper's row this method reproduces ("I: OLAF (long feedback)", olaf.experiments.paper), printed
    # beside it in the report; a label, not a setting: methods that differ only in it are the same method
    paper: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not self.name.strip():
            raise ConfigError("a method needs a name")
        try:
            check_paper_row(self.paper)
        except OlafError as exc:
            raise ConfigError(f"method {self.name!r}: {exc}") from None
        check_scheme(self.scheme)
        if self.recipe is not None:
            try:
                recipe_settings(self.recipe)
            except ConfigError as exc:
                raise ConfigError(f"method {self.name!r}: {exc}") from None
        if self.select is not None and self.select not in SCORED:
            raise ConfigError(f"method {self.name!r}: select must be one of {SCORED} (or left out), "
                              f"got {self.select!r}")
        if self.feedback not in FEEDBACK_KINDS:
            raise ConfigError(f"method {self.name!r}: feedback must be one of {FEEDBACK_KINDS}, got {self.feedback!r}")
        if isinstance(self.relabel, dict):
            try:
                self.relabel = strict_from_dict(RelabelConfig, self.relabel)
            except (ValueError, OlafError) as exc:
                raise ConfigError(f"method {self.name!r}: relabel: {exc}") from None

    @property
    def slug(self) -> str:
        return slug(self.name)


@dataclass
class RetrainSpec:
    epochs: int | None = None  # None: the pretraining schedule (the task's, or the experiment's `pretrain`)
    steps_per_epoch: int | None = None
    eval_every: int = 10
    eval_n: int = 50
    init: str = "scratch"  # or "pretrained": fine-tune the pretrained policy
    # "best": a cell scores its best checkpoint on the rollouts that chose it (the paper's protocol,
    # optimistic); "validation": the checkpoint is chosen on validation rollouts (their own seeds)
    # and scored on test_n test rollouts that every method shares; "last": no validation rollouts,
    # the last checkpoint (the weight average, where the recipe keeps one) scored on the test rollouts
    select: str = "best"
    test_n: int = 0
    # training runs per cell, each with its own training seed (olaf.seeds.train_seed) on the same data,
    # each choosing its checkpoint on validation; the cell scores their mean on the shared test rollouts
    train_runs: int = 1
    device: str = "auto"  # where cells train (olaf.policies.device); rollouts stay on CPU workers
    # how cells are optimized (olaf.policies.recipe.RECIPES); None: the retrained policy's default
    # (olaf.policies.recipe.default_recipe)
    recipe: str | None = None
    # the architecture cells retrain (a registered policy) and its preset; None: the pretrained policy's
    # (the task's, or the experiment's `pretrain` replacement), so a study can retrain another
    # architecture on the same pretraining and interactions
    policy: str | None = None
    preset: str | None = None
    # the retrained policy's settings replacing its preset's (e.g. {"lr": 0.0003}): a study of one
    # setting on the same pretraining and interactions; {}: the preset's own
    settings: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.init not in INITS:
            raise ConfigError(f"retrain.init must be one of {INITS}, got {self.init!r}")
        try:
            if self.recipe is not None:
                recipe_settings(self.recipe)
        except ConfigError as exc:
            raise ConfigError(f"retrain.recipe: {exc}") from None
        if self.select not in SELECTIONS:
            raise ConfigError(f"retrain.select must be one of {SELECTIONS}, got {self.select!r}")
        if (self.select in SCORED) != (self.test_n > 0):
            raise ConfigError("retrain.test_n (test rollouts) must be > 0 exactly when retrain.select is "
                             f"'validation' or 'last', got select {self.select!r} and test_n {self.test_n}")
        if self.train_runs > 1 and self.select not in SCORED:
            raise ConfigError(f"retrain.train_runs {self.train_runs} needs retrain.select "
                             "'validation' or 'last' (each run is scored on the shared test rollouts)")
        for name in ("eval_every", "eval_n", "train_runs"):
            if getattr(self, name) < 1:
                raise ConfigError(f"retrain.{name} must be >= 1, got {getattr(self, name)}")
        if not isinstance(self.settings, dict) or not all(isinstance(k, str) for k in self.settings):
            raise ConfigError(f"retrain.settings must map policy settings to values, e.g. {{\"lr\": 0.0003}}, "
                              f"got {self.settings!r}")
        if self.policy is not None:
            try:
                POLICY_CONFIGS.check(self.policy)
            except OlafError as exc:
                raise ConfigError(f"retrain.policy: {exc}") from None


@dataclass
class ExperimentConfig:
    name: str
    tasks: list[str]
    methods: list[MethodSpec]
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    description: str = ""
    critic: str = DEFAULT_CRITIC
    critic_options: dict[str, Any] = field(default_factory=dict)
    demos: int | None = None  # M; None: the task's calibrated default
    # the pretrained policy's other settings, replacing the task's calibrated ones
    # (olaf.envs.base.PretrainDefaults): noise, jitter, policy, preset, epochs, steps_per_epoch
    pretrain: dict[str, Any] = field(default_factory=dict)
    interactions: int = 100  # N per (task, seed, feedback kind)
    k: int = DEFAULT_K
    rounds: int = 1  # >1: collect again with each method's updated policy
    pretrain_eval_n: int = 50
    # the simulated user's settings beside feedback and intervene (olaf.users.simulated.SimulatedUserConfig)
    user: dict[str, Any] = field(default_factory=dict)
    retrain: RetrainSpec = field(default_factory=RetrainSpec)
    # why each frozen setting is what it is (setting -> one line): the paper's rule or a measurement
    reasons: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.tasks:
            raise ConfigError("tasks must name at least one task")
        for task in self.tasks:
            TASKS.check(task)
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ConfigError(f"seeds must be distinct and non-empty, got {self.seeds}")
        for seed in self.seeds:
            check_pipeline_seed(seed)
        CRITICS.check(self.critic)
        if not isinstance(self.methods, list) or not all(isinstance(m, (dict, MethodSpec)) for m in self.methods):
            raise ConfigError("methods must be a list of objects, one per method (name, scheme, relabel, ...)")
        self.methods = [strict_from_dict(MethodSpec, m) if isinstance(m, dict) else m for m in self.methods]
        if isinstance(self.retrain, dict):
            self.retrain = strict_from_dict(RetrainSpec, self.retrain)
        if not self.methods:
            raise ConfigError("methods must list at least one method")
        slugs = [m.slug for m in self.methods]
        if len(set(slugs)) != len(slugs):
            raise ConfigError(f"method names must be distinct, got {[m.name for m in self.methods]}")
        if self.user:
            from olaf.interact import OWN_USER_SETTINGS
            from olaf.users.simulated import SimulatedUserConfig

            fixed = set(OWN_USER_SETTINGS) & set(self.user)
            if fixed:
                raise ConfigError(f"user: {', '.join(sorted(fixed))} is set per method, not here")
            try:
                strict_from_dict(SimulatedUserConfig, self.user)
            except (TypeError, ValueError, OlafError) as exc:
                raise ConfigError(f"user: {exc}") from None
        check_pretrain(self.pretrain)
        if self.retrain.policy is not None or self.retrain.preset is not None or self.retrain.settings:
            self._check_retrained_policy()
        for key, why in self.reasons.items():
            if not isinstance(why, str) or not why.strip():
                raise ConfigError(f"reasons.{key} must be a non-empty line saying why, got {why!r}")
        for name in ("interactions", "k", "rounds", "pretrain_eval_n"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.rounds > 1 and self.retrain.train_runs > 1:
            raise ConfigError(f"retrain.train_runs {self.retrain.train_runs} with rounds {self.rounds}: several "
                             "training runs per cell are built for one round only (a round collects with one policy)")
        for method in self.methods:
            if method.select is not None and self.retrain.select not in SCORED:
                raise ConfigError(f"method {method.name!r}: select {method.select!r} needs retrain.select 'validation' "
                                 f"or 'last' (test rollouts every method shares), got {self.retrain.select!r}")
            if self.selection(method) == "last" and self.rounds > 1:
                raise ConfigError(f"method {method.name!r}: select 'last' is built for one round "
                                  f"(rounds {self.rounds})")
            settings = self.relabel_settings(method)
            if (settings is not None and not critic_traits(settings.critic).writes_actions
                    and not Proposal(settings.proposal).chooses):
                writers = [name for name, traits in TRAITS.items() if traits.writes_actions]
                raise ConfigError(f"method {method.name!r}: proposal {settings.proposal!r} needs an LLM critic "
                                  f"that writes actions ({', '.join(writers)}); the {settings.critic} critic "
                                  "chooses among one-dimensional moves")

    def _check_retrained_policy(self) -> None:
        """Refuse a ``retrain.policy`` / ``preset`` / ``settings`` the cells could not train with, at load."""
        from olaf.retrain import retrain_config

        if self.retrain.init == "pretrained":
            raise ConfigError("retrain.policy, retrain.preset and retrain.settings retrain from scratch: with "
                              "retrain.init 'pretrained' a cell fine-tunes the pretrained policy, its architecture "
                              "and settings")
        preset = "retrain.preset" if self.retrain.preset is not None else "pretrain.preset (or the task's)"
        for task in self.tasks:  # the architecture at its preset first, then with the settings replaced
            for where, settings in ((preset, None), ("retrain.settings", self.retrain.settings)):
                try:
                    retrain_config(task, ["demos"], pretrain=self.pretrain, policy=self.retrain.policy,
                                   preset=self.retrain.preset, policy_settings=settings).policy_config()
                except (OlafError, TypeError, ValueError) as exc:
                    raise ConfigError(f"{where} for the retrained {self.retrain.policy or 'policy'}: {exc}") from None

    def selection(self, method: MethodSpec) -> str:
        """How ``method``'s checkpoint is chosen: its own ``select``, else ``retrain.select``."""
        return method.select or self.retrain.select

    def recipe_of(self, task: str, method: MethodSpec | None = None) -> str:
        """The recipe a cell of ``method`` (None: BC's) on ``task`` retrains with: the method's own, else
        ``retrain.recipe``, else the retrained policy's default (olaf.policies.recipe.default_recipe)."""
        named = (method.recipe if method is not None else None) or self.retrain.recipe
        return named or default_recipe(self.train_config(task, ["demos"], 0, method=method).policy)

    def train_config(self, task: str, data: list[str], seed: int, *, method: MethodSpec | None = None,
                     init: str | Path | None = None, eval_workers: int = 1, select: str | None = None) -> TrainConfig:
        """How a cell of ``method`` (None: BC's, the uniform scheme) retrains on ``data`` with the
        training seed ``seed``: the one owner of a cell's architecture (``retrain.policy``, else the
        experiment's pretraining policy), schedule, recipe and checkpoint rule (``select`` replaces
        the method's)."""
        from olaf.retrain import retrain_config
        from olaf.seeds import EVAL_SEED_BASE, VALIDATION_SEED_BASE

        retrain = self.retrain
        select = select or (retrain.select if method is None else self.selection(method))
        return retrain_config(
            task, data, seed=seed, epochs=retrain.epochs, steps_per_epoch=retrain.steps_per_epoch,
            # "last": no validation rollouts; the last checkpoint is scored on the test rollouts
            eval_every=0 if select == "last" else retrain.eval_every, eval_n=retrain.eval_n,
            eval_seed=VALIDATION_SEED_BASE if select == "validation" else EVAL_SEED_BASE, eval_workers=eval_workers,
            scheme="uniform" if method is None else method.scheme,
            scheme_options=None if method is None else method.scheme_options, init=init, device=retrain.device,
            # None: retrain_config resolves the retrained policy's default (recipe_of names it)
            recipe=(method.recipe if method is not None else None) or retrain.recipe, pretrain=self.pretrain,
            policy=retrain.policy, preset=retrain.preset, policy_settings=retrain.settings)

    def relabel_settings(self, method: MethodSpec) -> RelabelConfig | None:
        """The method's relabel settings with its critic resolved (None: the method is not relabeled)."""
        return None if method.relabel is None else method.relabel.resolved(self.critic)

    def critic_options_for(self, critic: str) -> dict[str, Any]:
        """The backend options a relabeling with ``critic`` gets (only the LLM critic takes any)."""
        return self.critic_options if critic_traits(critic).takes_options else {}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExperimentConfig:
        return strict_from_dict(cls, data)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# Settings added to experiment configs after some folders had run, with the value every run before them
# had: a folder's saved config.json that does not name one ran with it. A retrain.recipe left out there
# is "plain", the only recipe then, not today's default (the retrained policy's, olaf.policies.recipe).
ADDED_LATER: dict[str, dict[str, Any]] = {
    "retrain": {"recipe": "plain", "settings": {}},
    "relabel": {"rule": "paper", "reference": "teacher", "other": "hold", "gripper": "keep", "yaw": "keep",
                "hold": "any"},  # the values then, spelled out: not today's defaults, which may change
}


def as_it_ran(data: dict[str, Any]) -> dict[str, Any]:
    """A saved config (an experiment folder's config.json) with each setting it does not name set to
    the value it ran with (``ADDED_LATER``), so an old folder is read, reported and archived as it
    ran, not under today's defaults."""
    out = json.loads(json.dumps(data))
    if not isinstance(out, dict):
        return out  # from_dict names what is wrong with it
    retrain = out.setdefault("retrain", {})
    if isinstance(retrain, dict):  # else from_dict names what is wrong with it
        for key, value in ADDED_LATER["retrain"].items():
            retrain.setdefault(key, json.loads(json.dumps(value)))
    methods = out.get("methods")
    for method in methods if isinstance(methods, list) else []:
        if isinstance(method, dict) and isinstance(method.get("relabel"), dict):
            for key, value in ADDED_LATER["relabel"].items():
                method["relabel"].setdefault(key, value)
    return out


# what `pretrain` may replace: PretrainDefaults' fields but M (the top-level `demos`) and its note
PRETRAIN_KEPT = ("demos", "failures")
RULES = {"float": "a number >= 0", "int": "an integer >= 1", "str": "a non-empty name"}


def pretrain_settings() -> dict[str, str]:
    """Each setting a config's `pretrain` may replace, with what it must be (from its field's type)."""
    return {f.name: "a registered policy" if f.name == "policy" else RULES[str(f.type)]
            for f in fields(PretrainDefaults) if f.name not in PRETRAIN_KEPT}


def check_pretrain(settings: dict[str, Any]) -> None:
    """Refuse a `pretrain` entry that pretraining would not take, naming the key and what it must be."""
    from olaf.policies import POLICIES

    if "demos" in settings:
        raise ConfigError("pretrain.demos: the number of demos M is the top-level 'demos'")
    known = pretrain_settings()
    unknown = sorted(set(settings) - set(known))
    if unknown:
        raise ConfigError(f"pretrain: unknown setting(s) {unknown}; known: {', '.join(known)}")
    for key, value in settings.items():
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if key == "policy":
            ok = isinstance(value, str) and value in POLICIES.names()
        elif known[key] == RULES["float"]:
            ok = number and value >= 0
        elif known[key] == RULES["int"]:
            ok = number and isinstance(value, int) and value >= 1
        else:
            ok = isinstance(value, str) and bool(value)
        if not ok:
            raise ConfigError(f"pretrain.{key} must be {known[key]}, got {value!r}")


def load_config(source: str, overrides: dict[str, Any] | None = None) -> ExperimentConfig:
    """A preset by name (``table1``...) or a JSON file; ``overrides`` replace top-level keys.

    A file may name others in ``"extends"`` (a path relative to itself, or a list of them, laid in
    order): the file's keys are laid over its bases', dicts key by key (so a base's ``reasons`` are
    written once), everything else replaced.
    """
    if source in PRESETS:
        text = resources.files("olaf").joinpath("presets", f"{source}.json").read_text()
        data = _parse(text, f"preset {source}")
        where = f"preset {source}"
    else:
        path = Path(source)
        if not path.is_file():
            raise OlafError(f"{source}: no such config file, and not a preset (presets: {', '.join(PRESETS)})")
        data, where = read_config_file(path), str(path)
    data.update(overrides or {})
    try:
        return ExperimentConfig.from_dict(data)
    except (ValueError, TypeError, OlafError) as exc:
        raise OlafError(f"{where}: {exc}") from None


def read_config_file(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """A config file's keys with its ``extends`` chain resolved (not yet checked as a config)."""
    resolved = path.resolve()
    if resolved in seen:
        raise OlafError(f"{path}: 'extends' loops back to itself ({' -> '.join(str(p) for p in (*seen, resolved))})")
    data = _parse(path.read_text(), str(path))
    bases = data.pop("extends", [])
    names = [bases] if isinstance(bases, str) else bases
    if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
        raise OlafError(f"{path}: 'extends' must name a config file or a list of them, got {bases!r}")
    merged: dict[str, Any] = {}
    for name in names:
        base_path = path.parent / name
        if not base_path.is_file():
            raise OlafError(f"{path}: extends {name!r}, which is not a file ({base_path})")
        merged = merge_config(merged, read_config_file(base_path, (*seen, resolved)))
    return merge_config(merged, data)


def merge_config(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` laid over ``base``: dicts merged key by key, any other value replaced."""
    merged = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = merge_config(merged[key], value)
        else:
            merged[key] = value
    return merged


def _parse(text: str, where: str) -> dict[str, Any]:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise OlafError(f"{where}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise OlafError(f"{where}: a config is a JSON object of settings, got a JSON {type(data).__name__}")
    return data
