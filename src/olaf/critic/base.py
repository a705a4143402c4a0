"""The critic interface: a relabel query in, a decision out.

A :class:`Query` is everything a critic may use at one state: the task's text, the textualized
state, the :class:`~olaf.critic.scene.Scene` parsed from it, the correction (empty for the
no-feedback variant), the policy's original action, and, for the oracle only, the simulated
user's privileged intent. A :class:`Decision` is the critic's answer: a candidate index and a
gripper value (one-dimensional proposals) or a 7-D action (llm-gives / llm-edits), or a failure
with its reason. Every decision carries an audit record (prompts and answers, or the intent the
reader found) that the relabel log keeps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from olaf.critic.cache import Ledger
from olaf.critic.proposals import Proposal
from olaf.critic.scene import Scene, scene_of
from olaf.data.episode import Episode
from olaf.data.interactions import pre_intervention_steps
from olaf.envs.base import TaskEnv

PROTOCOLS = ("cot+summary", "structured")  # how an LLM critic answers: the paper's, or one JSON call
DEFAULT_PROTOCOL = PROTOCOLS[0]
DEFAULT_TEMPERATURE = 0.5


@dataclass
class Query:
    task: str
    task_text: str
    state_text: str
    scene: Scene
    correction: str
    original: np.ndarray
    kind: str = "long"  # the correction's feedback kind (long / short / none)
    privileged: dict[str, Any] | None = None  # the simulated user's intent (oracle only)


@dataclass
class Decision:
    ok: bool
    index: int | None = None
    grip: float | None = None  # -1 open, +1 closed; None: keep the original action's
    action_ints: list[int] | None = None
    error: str = ""
    audit: dict[str, Any] = field(default_factory=dict)

    def grip_name(self) -> str:
        return "keep" if self.grip is None else ("open" if self.grip < 0 else "close")


class Critic(Protocol):
    name: str
    proposal: Proposal
    ledger: Ledger

    def decide(self, query: Query) -> Decision:
        ...


def query_at(env: TaskEnv, state: np.ndarray, correction: str, original: np.ndarray, kind: str = "long",
             privileged: dict[str, Any] | None = None) -> Query:
    """The query for the simulator state ``state`` (restored into ``env``)."""
    env.set_state(state)
    return Query(task=env.name, task_text=env.task_text(), state_text=env.state_text(), scene=scene_of(env),
                 correction=correction, original=np.asarray(original, dtype=np.float64), kind=kind,
                 privileged=privileged)


def stop_query(env: TaskEnv, episode: Episode, stop: dict[str, Any], k: int, correction: str) -> Query:
    """The query about a stop (Basic mode): the state at the stop, the policy's last action before
    it, ``correction`` (the stop's text, or "" for the no-feedback variant)."""
    steps = pre_intervention_steps(episode.action_modes, stop["step"], k)
    last = steps[-1] if steps else max(stop["step"] - 1, 0)
    return query_at(env, stop["state"], correction, episode.actions[last], stop["kind"], stop["intent"])
