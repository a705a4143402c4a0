"""The interaction loop: the robot runs its policy, a user may stop it, correct it, take over.

The same loop serves every user (simulated, keyboard, browser) and, through the TaskEnv
interface, a real robot. Each episode is written as soon as it ends, with per-step
``action_modes`` (0 robot, 1 intervention), ``intv_labels`` (-10 on the K robot steps before each
stop) and a ``corrections`` table (one row per stop: the step, the text, its kind, the mistake,
the user's intent, and the simulator state at the stop so the critic can textualize it).
Without intervention an episode ends at its first stop (the paper's verbal-only setting).
"""

from __future__ import annotations

import collections
import json
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from olaf.critic import CRITICS, DEFAULT_CRITIC
from olaf.data.episode import Episode, EpisodeRecorder
from olaf.data.hdf5 import check_output_path
from olaf.data.interactions import (
    CORRECTIONS_KEY,
    DEFAULT_K,
    INTERACT_ATTR,
    INTV_LABELS_KEY,
    instruction_cues,
    label_episode,
)
from olaf.data.recording import recording
from olaf.data.schema import ActionMode
from olaf.envs.base import TaskEnv
from olaf.errors import ConfigError, OlafError
from olaf.evaluate import check_task, make_eval_env
from olaf.policies.checkpoint import load_policy
from olaf.policies.runner import PolicyRunner
from olaf.seeds import interaction_seed
from olaf.users import USERS
from olaf.users.base import FEEDBACK_KINDS, Correction, User
from olaf.users.human import HumanUser

# the settings an interaction run gives its user itself (per feedback kind and takeover), never a user option
OWN_USER_SETTINGS = ("feedback", "intervene")


@dataclass
class InteractConfig:
    task: str
    policy: str
    user: str = "simulated"
    feedback: str = "long"
    n: int = 100
    intervene: bool = False
    k: int = DEFAULT_K
    seed: int = 0
    max_stops: int = 3
    # the user's own settings: for the simulated user olaf.users.simulated.SimulatedUserConfig's
    # (reference, vague_rate, wrong_rate, ...), which owns them; an experiment's `user` arrives here
    user_options: dict[str, Any] = field(default_factory=dict)
    # the critic a person's corrections are read back with, at this config's K ("none": no read-back)
    readback: str = DEFAULT_CRITIC

    def __post_init__(self) -> None:
        USERS.check(self.user)
        fixed = sorted(set(OWN_USER_SETTINGS) & set(self.user_options))
        if fixed:
            raise ConfigError(f"user options: {', '.join(fixed)} is this config's own setting, not a user option")
        if self.readback != "none":
            CRITICS.check(self.readback)
        if self.feedback not in FEEDBACK_KINDS:
            raise OlafError(f"unknown feedback kind {self.feedback!r}; known: {', '.join(FEEDBACK_KINDS)}")
        for name in ("n", "k", "max_stops"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")


def _corrections_table(stops: list[tuple[int, Correction, np.ndarray, str]], state_dim: int) -> dict[str, np.ndarray]:
    return {
        "step": np.array([s for s, _, _, _ in stops], dtype=np.int64),
        "text": np.array([c.text for _, c, _, _ in stops], dtype=object),
        "kind": np.array([c.kind for _, c, _, _ in stops], dtype=object),
        "mistake": np.array([c.mistake for _, c, _, _ in stops], dtype=object),
        "intent": np.array([json.dumps(c.intent) for _, c, _, _ in stops], dtype=object),
        "onset": np.array([c.onset for _, c, _, _ in stops], dtype=np.int64),
        "delay": np.array([s - c.onset if c.onset >= 0 else -1 for s, c, _, _ in stops], dtype=np.int64),
        "state_text": np.array([text for _, _, _, text in stops], dtype=object),
        "flags": np.array([json.dumps(instruction_cues(c.text)) for _, c, _, _ in stops], dtype=object),
        "state": np.array([state for _, _, state, _ in stops], dtype=np.float64).reshape(len(stops), state_dim),
    }


def run_interaction_episode(env: TaskEnv, runner: PolicyRunner, user: User, seed: int, k: int = DEFAULT_K,
                            max_stops: int = 3) -> Episode:
    """One episode: ``runner`` (anything with reset / check_obs / act) drives until ``user`` stops it."""
    obs = env.reset(seed=seed)
    runner.reset(seed)
    runner.check_obs(obs)
    user.reset(env, seed)
    recorder = EpisodeRecorder()
    stops: list[tuple[int, Correction, np.ndarray, str]] = []
    mode, result = ActionMode.ROBOT, None
    while env.t < env.horizon:
        state = env.get_state()
        if mode == ActionMode.INTERVENTION:
            action = user.intervene(env)
            if action is None:
                mode = ActionMode.ROBOT
                continue
        else:
            action = runner.act(obs)
        result = env.step(action)
        recorder.add(obs, state, action, result.reward, result.obs, result.done, mode)
        obs = result.obs
        if result.done:
            break
        if mode == ActionMode.ROBOT:
            correction = user.observe(env, action)
            if correction is not None:
                stops.append((env.t, correction, env.get_state(), env.state_text()))
                if len(stops) >= max_stops or not user.wants_to_intervene():
                    break
                mode = ActionMode.INTERVENTION
    if len(recorder) == 0:
        raise OlafError("the episode ended before the robot took a step")
    success = bool(result is not None and result.success)
    episode = recorder.finish({"seed": seed, "success": success, "source": "interaction", "user": user.name,
                               "stops": len(stops)})
    episode.dones[-1] = 1
    episode.extras[INTV_LABELS_KEY] = label_episode(episode.action_modes, [s for s, *_ in stops], k)
    episode.tables[CORRECTIONS_KEY] = _corrections_table(stops, episode.states.shape[1])
    readbacks = getattr(user, "readbacks", None)
    if getattr(user, "reader", None) is not None and readbacks is not None:
        episode.attrs["readbacks"] = [dict(r) for r in readbacks]  # what the person was told, per reading
    return episode


@dataclass
class InteractSummary:
    path: str
    episodes: int = 0
    successes: int = 0
    stops: int = 0
    interventions: int = 0
    intervention_steps: int = 0
    mistakes: collections.Counter = field(default_factory=collections.Counter)
    samples: list[tuple[str, str]] = field(default_factory=list)  # (mistake, text)
    seconds: float = 0.0
    interrupted: bool = False

    def add(self, episode: Episode) -> None:
        self.episodes += 1
        self.successes += int(episode.attrs["success"])
        table = episode.tables[CORRECTIONS_KEY]
        self.stops += len(table["step"])
        self.mistakes.update(str(m) or "unlabeled" for m in table["mistake"])
        self.samples += [(str(m), str(t)) for m, t in zip(table["mistake"], table["text"])]
        modes = episode.action_modes
        self.intervention_steps += int(np.sum(modes == int(ActionMode.INTERVENTION)))
        self.interventions += int(np.sum(np.diff(np.r_[0, modes == int(ActionMode.INTERVENTION)]) == 1))

    def text(self) -> str:
        mix = ", ".join(f"{name} {count}" for name, count in self.mistakes.most_common()) or "none"
        head = "interrupted; kept" if self.interrupted else "wrote"
        return (f"{head} {self.episodes} episodes to {self.path} in {self.seconds:.0f} s: {self.stops} stops "
                f"({mix}); {self.interventions} interventions ({self.intervention_steps} steps); "
                f"{self.successes} successes")


def make_user(config: InteractConfig) -> User:
    from olaf.users.simulated import SimulatedUserConfig

    cls = USERS.load(config.user)
    if config.user == "simulated":
        options = SimulatedUserConfig(feedback=config.feedback, intervene=config.intervene, **config.user_options)
        return cls(options, seed=config.seed)
    if issubclass(cls, HumanUser):
        return cls(reader=make_reader(config.readback, config.k), **config.user_options)
    return cls(**config.user_options)


def make_reader(critic: str, k: int, grounded: Mapping[str, str] | None = None):
    """The read-back a person gets (None for "none"), at the K their episodes' labels use, saying the
    move of the grounded rule with these settings (None: of the paper's rule)."""
    if critic == "none":
        return None
    from olaf.critic import critic_traits
    from olaf.critic.readback import Reader

    if not critic_traits(critic).reads_words:
        raise OlafError(f"the {critic} critic reads the simulated user's intent, not a person's words: it cannot "
                        "say back what a person meant (use embedded, keyword or heads, or none)")
    return Reader(critic, k=k, grounded=grounded)


def interact(config: InteractConfig, out: str | Path, overwrite: bool = False, progress: bool = True,
             user: User | None = None) -> InteractSummary:
    """Collect ``n`` interaction episodes into ``out``, each written as soon as it ends."""
    out = check_output_path(out, overwrite)
    policy, info = load_policy(config.policy)
    check_task(info, config.task)
    user = user or make_user(config)
    env = make_eval_env(policy, config.task, horizon=None, video=False)
    runner = PolicyRunner(policy)
    summary = InteractSummary(path=str(out))
    start = time.time()
    try:
        with recording(out, env.env_args(), {INTERACT_ATTR: asdict(config)}, overwrite=overwrite, total=config.n,
                       desc=f"interact {config.task}", unit="ep", progress=progress) as rec:
            for i in range(config.n):
                episode = run_interaction_episode(env, runner, user, interaction_seed(config.seed, i), k=config.k,
                                                  max_stops=config.max_stops)
                rec.add(episode)
                summary.add(episode)
                rec.bar.update(1)
                rec.bar.set_postfix(stops=summary.stops, success=summary.successes)
    finally:
        env.close()
    summary.interrupted = rec.interrupted
    summary.seconds = time.time() - start
    return summary
