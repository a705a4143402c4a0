"""Tasks, registered lazily by name, and their scripted experts."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from olaf.registry import Registry

if TYPE_CHECKING:
    from olaf.envs.base import EnvConfig, PretrainDefaults, TaskEnv
    from olaf.envs.expert import ExpertConfig, ScriptedExpert

TASKS = Registry(
    "task",
    {
        "can": "olaf.envs.can:PickPlaceCan",
        "square": "olaf.envs.square:NutAssemblySquare",
        "threading": "olaf.envs.threading:Threading",
        "coffee": "olaf.envs.coffee:Coffee",
    },
)

EXPERTS = Registry(
    "expert",
    {
        "can": "olaf.envs.can:CanExpert",
        "square": "olaf.envs.square:SquareExpert",
        "threading": "olaf.envs.threading:ThreadingExpert",
        "coffee": "olaf.envs.coffee:CoffeeExpert",
    },
)

# Markov teachers: the same waypoints as the task's expert, chosen from the state alone, so that
# they label any robot state consistently (the simulated user's ``reference="teacher"``)
TEACHERS = Registry(
    "teacher",
    {
        "can": "olaf.envs.can:CanTeacher",
        "square": "olaf.envs.square:SquareTeacher",
    },
)
# Teachers that passed the soundness check (benchmarks/development/teacher_check.py: their labels on every
# robot step of the development seeds' interactions, retrained, must beat BC): ``auto`` uses only
# these. Square's fails it (benchmarks/RESULTS.md), so ``auto`` keeps Square's plan expert.
CHECKED_TEACHERS = ("can",)


def make_env(task: str | EnvConfig, **overrides: Any) -> TaskEnv:
    """Build a task environment from its name (with EnvConfig overrides) or a full config."""
    from olaf.envs.base import EnvConfig

    config = task if isinstance(task, EnvConfig) else EnvConfig(task=TASKS.check(task), **overrides)
    return TASKS.load(config.task)(config)


def env_from_args(env_args: dict[str, Any], where: str, cameras: bool = False) -> TaskEnv:
    """The task environment a dataset was recorded in (its ``env_args``), low-dim unless ``cameras``."""
    from olaf.envs.base import EnvConfig
    from olaf.errors import DatasetError

    olaf = env_args.get("olaf") or {}
    if "config" not in olaf:
        raise DatasetError(f"{where}: env_args has no olaf task config (not written by olaf?)")
    return make_env(EnvConfig(**{**olaf["config"], "cameras": cameras}))


def pretrain_defaults(task: str, **overrides: Any) -> PretrainDefaults:
    """A task's calibrated pretraining settings (demos, policy, schedule), with ``overrides`` replaced."""
    from dataclasses import replace

    return replace(TASKS.load(task).pretrain, **overrides)


def make_expert(env: TaskEnv, config: ExpertConfig | None = None, seed: int = 0,
                reference: str = "plan") -> ScriptedExpert:
    """The task's scripted expert (``plan``: its state machine) or its Markov teacher (``teacher``)."""
    from olaf.errors import OlafError

    if reference == "plan":
        return EXPERTS.load(env.name)(env, config, seed=seed)
    if reference != "teacher":
        raise OlafError(f"unknown reference {reference!r}; known: plan, teacher")
    if env.name not in TEACHERS:
        raise OlafError(f"task {env.name!r} has no Markov teacher yet (tasks with one: {', '.join(TEACHERS)}); "
                        "use reference 'plan'")
    return TEACHERS.load(env.name)(env, config, seed=seed)
