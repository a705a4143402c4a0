"""Tasks, registered lazily by name, and their scripted experts."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from olaf.registry import Registry

if TYPE_CHECKING:
    from olaf.envs.base import EnvConfig, TaskEnv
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


def make_env(task: str | EnvConfig, **overrides: Any) -> TaskEnv:
    """Build a task environment from its name (with EnvConfig overrides) or a full config."""
    from olaf.envs.base import EnvConfig

    config = task if isinstance(task, EnvConfig) else EnvConfig(task=TASKS.check(task), **overrides)
    return TASKS.load(config.task)(config)


def make_expert(env: TaskEnv, config: ExpertConfig | None = None, seed: int = 0) -> ScriptedExpert:
    return EXPERTS.load(env.name)(env, config, seed=seed)
