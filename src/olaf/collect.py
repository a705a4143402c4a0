"""Collect scripted-expert demonstrations into a dataset, episode by episode."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

from olaf.data.episode import Episode, EpisodeRecorder
from olaf.data.hdf5 import check_output_path
from olaf.data.recording import recording
from olaf.data.schema import ActionMode
from olaf.envs import TASKS, make_env, make_expert
from olaf.envs.base import EnvConfig, TaskEnv
from olaf.envs.expert import ExpertConfig, ScriptedExpert
from olaf.errors import ConfigError


@dataclass
class CollectConfig:
    """One demo collection; saved in the dataset's attrs so it can be reproduced."""

    task: str
    n: int = 50
    seed: int = 0
    noise: float = 0.0
    jitter: float = 0.0
    cameras: bool = False
    keep_failures: bool = False
    max_attempts: int | None = None

    def __post_init__(self) -> None:
        TASKS.check(self.task)
        if self.n < 1:
            raise ConfigError(f"n must be >= 1, got {self.n}")
        ExpertConfig(noise=self.noise, jitter=self.jitter)
        if self.max_attempts is not None and self.max_attempts < self.n:
            raise ConfigError(f"max_attempts ({self.max_attempts}) must be >= n ({self.n})")

    @property
    def attempts(self) -> int:
        return self.max_attempts or 3 * self.n


@dataclass
class CollectSummary:
    path: str
    kept: int
    attempts: int
    successes: int
    mean_length: float
    seconds: float
    interrupted: bool

    def text(self) -> str:
        rate = self.successes / max(self.attempts, 1)
        status = "interrupted; kept" if self.interrupted else "wrote"
        return (f"{status} {self.kept} demos to {self.path} ({self.successes}/{self.attempts} expert "
                f"episodes succeeded, {rate:.0%}; mean length {self.mean_length:.0f} steps; "
                f"{self.seconds:.0f} s)")


def run_expert_episode(env: TaskEnv, expert: ScriptedExpert, seed: int) -> Episode:
    """One seeded expert episode, recorded with demo labels."""
    obs = env.reset(seed=seed)
    expert.reset(seed=seed)
    recorder = EpisodeRecorder()
    result = None
    for _ in range(env.horizon):
        state = env.get_state()
        action = expert.act()
        result = env.step(action)
        recorder.add(obs, state, action, result.reward, result.obs, result.done, ActionMode.DEMO)
        obs = result.obs
        if result.done:
            break
    success = bool(result is not None and result.success)
    return recorder.finish({"seed": seed, "success": success, "source": "expert"})


def collect_demos(config: CollectConfig, out: str | Path, overwrite: bool = False,
                  progress: bool = True) -> CollectSummary:
    """Run the expert until ``n`` demos are kept (failed episodes are dropped unless asked).

    Every kept demo is on disk as soon as it finishes; Ctrl-C or SIGTERM stops the collection
    and leaves a valid file with the demos finished so far.
    """
    out = check_output_path(out, overwrite)
    env = make_env(EnvConfig(task=config.task, cameras=config.cameras))
    expert = make_expert(env, ExpertConfig(noise=config.noise, jitter=config.jitter), seed=config.seed)
    start = time.time()
    attempts = successes = 0
    lengths: list[int] = []
    try:
        with recording(out, env.env_args(), {"olaf_collect": asdict(config)}, overwrite=overwrite,
                       total=config.n, desc=f"collect {config.task}", unit="demo", progress=progress) as rec:
            while len(rec) < config.n and attempts < config.attempts:
                episode = run_expert_episode(env, expert, seed=config.seed + attempts)
                attempts += 1
                successes += int(episode.attrs["success"])
                if episode.attrs["success"] or config.keep_failures:
                    rec.add(episode)
                    lengths.append(len(episode))
                    rec.bar.update(1)
                rec.bar.set_postfix(success=f"{successes}/{attempts}")
    finally:
        env.close()
    return CollectSummary(
        path=str(out),
        kept=len(lengths),
        attempts=attempts,
        successes=successes,
        mean_length=sum(lengths) / max(len(lengths), 1),
        seconds=time.time() - start,
        interrupted=rec.interrupted,
    )
