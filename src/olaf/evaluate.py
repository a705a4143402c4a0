"""Success rate of a policy over seeded rollouts, in parallel processes, with optional MP4s."""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from olaf.envs import make_env
from olaf.envs.base import EnvConfig, TaskEnv
from olaf.errors import OlafError
from olaf.files import atomic_write
from olaf.policies.base import BCPolicy, is_image_key
from olaf.policies.checkpoint import PolicyInfo, load_policy
from olaf.policies.runner import BatchedRunner, PolicyRunner
from olaf.seeds import EVAL_SEED_BASE
from olaf.signals import die_with_parent

RolloutMap = Callable[[Callable[[tuple], Any], list[tuple]], list[Any]]


@dataclass(frozen=True)
class Rollouts:
    """Where an evaluation's rollouts run: in ``workers`` chunks, each chunk in a local process
    (``map`` None) or through ``map(worker, jobs)`` (an executor's fan-out, e.g. Ray tasks)."""

    workers: int = 1
    map: RolloutMap | None = None
    backend: str = "processes"

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise OlafError(f"workers must be >= 1, got {self.workers}")

    def describe(self) -> str:
        return f"{self.backend} x{self.workers}"


@dataclass
class EvalResult:
    task: str
    n: int
    successes: int
    mean_length: float
    seconds: float
    episodes: list[dict[str, Any]] = field(default_factory=list)
    videos: list[str] = field(default_factory=list)

    @property
    def success_rate(self) -> float:
        return self.successes / max(self.n, 1)

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "success_rate": self.success_rate}

    def text(self) -> str:
        return (f"{self.task}: success {self.successes}/{self.n} = {self.success_rate:.1%}, "
                f"mean length {self.mean_length:.0f} steps ({self.seconds:.0f} s)")


def mean_std(rates: list[float]) -> str:
    """Success rates over seeds as the paper prints them: mean +/- std in percent."""
    values = 100.0 * np.asarray(rates, dtype=np.float64)
    return f"{values.mean():.1f} ± {values.std():.1f}"


def check_task(info: PolicyInfo, task: str) -> None:
    if info.task != task:
        raise OlafError(f"the policy was trained for task {info.task!r}, not {task!r}")


def make_eval_env(policy: BCPolicy, task: str, horizon: int | None, video: bool, fast: bool = True) -> TaskEnv:
    cameras = video or any(is_image_key(k) for k in policy.config.obs_keys)
    return make_env(EnvConfig(task=task, horizon=horizon, cameras=cameras, fast=fast))


def rollout(env: TaskEnv, runner: PolicyRunner, seed: int, frames: list[np.ndarray] | None = None,
            observations: list[dict[str, np.ndarray]] | None = None) -> dict[str, Any]:
    """One seeded episode; the policy's sampling is seeded by the same seed. ``frames`` collects
    the agent-view images, ``observations`` (a copy of) every observation the policy acted on."""
    obs = env.reset(seed=seed)
    runner.reset(seed)
    runner.check_obs(obs)
    result = None
    for _ in range(env.horizon):
        if observations is not None:  # copies: an environment may reuse its observation buffers
            observations.append({k: np.copy(v) for k, v in obs.items()})
        result = env.step(runner.act(obs))
        obs = result.obs
        if frames is not None:
            frames.append(obs["agentview_image"])
        if result.done:
            break
    return {"seed": seed, "success": bool(result and result.success), "length": env.t,
            "final_stage": result.stage if result else env.stages[0]}


def batched_rollouts(envs: list[TaskEnv], runner: BatchedRunner, seeds: list[int],
                     frames: dict[int, list[np.ndarray]] | None = None,
                     on_episode: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """:func:`rollout` for every seed, ``len(envs)`` at a time in lock step (an env takes the next
    seed when its episode ends), each step's actions in one forward pass; in seed order."""
    pending, live, episodes = list(seeds), {}, []

    def start(slot: int) -> None:
        seed = pending.pop(0)
        obs = envs[slot].reset(seed=seed)
        runner.reset(slot, seed)
        runner.check_obs(obs)
        live[slot] = (seed, obs)

    for slot in range(min(len(envs), len(pending))):
        start(slot)
    while live:
        actions = runner.act({slot: obs for slot, (_, obs) in live.items()})
        for slot, action in actions.items():
            env, (seed, _) = envs[slot], live[slot]
            result = env.step(action)
            live[slot] = (seed, result.obs)
            if frames is not None and seed in frames:
                frames[seed].append(result.obs["agentview_image"])
            if result.done or env.t >= env.horizon:
                episodes.append({"seed": seed, "success": bool(result.success), "length": env.t,
                                 "final_stage": result.stage})
                if on_episode is not None:
                    on_episode(episodes[-1])
                del live[slot]
                if pending:
                    start(slot)
    return sorted(episodes, key=lambda e: e["seed"])


def _write_video(path: Path, frames: list[np.ndarray], fps: int = 20) -> None:
    """H.264 MP4 of the frames, scaled 3x, encoded in this process with PyAV.

    In-process on purpose: a writer that forks an ffmpeg binary (imageio-ffmpeg runs ``os.setpgrp``
    in the child) can deadlock when it forks from a thread of a process whose other threads hold
    FFmpeg objects (the page pipeline thread after a LeRobot export or import hung so in CI).
    """
    try:
        import av
    except ImportError:
        raise OlafError("writing videos needs the 'video' extra: pip install 'olaf[video]'") from None
    big = [np.repeat(np.repeat(f, 3, 0), 3, 1) for f in frames]
    height, width = big[0].shape[:2]
    pad = ((0, height % 2), (0, width % 2), (0, 0))  # yuv420p needs even sides
    with atomic_write(path) as tmp, av.open(str(tmp), "w", format="mp4") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.width, stream.height, stream.pix_fmt = width + width % 2, height + height % 2, "yuv420p"
        for frame in big:
            image = np.ascontiguousarray(np.pad(frame, pad, mode="edge"))
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def _run_seeds(policy: BCPolicy, task: str, seeds: list[int], horizon: int | None, video_dir: str | None,
               video_seeds: set[int], progress: bool, fast: bool = True,
               batch: int = 1) -> tuple[list[dict[str, Any]], list[str]]:
    video = video_dir is not None
    if batch > 1:
        envs = [make_eval_env(policy, task, horizon, video, fast) for _ in range(min(batch, len(seeds)))]
        clips: dict[int, list[np.ndarray]] = {seed: [] for seed in video_seeds if seed in seeds}
        try:
            with tqdm(total=len(seeds), desc=f"eval {task} (x{len(envs)})", unit="ep", disable=not progress,
                      leave=False) as bar:
                episodes = batched_rollouts(envs, BatchedRunner(policy, len(envs)), seeds,
                                            clips if video else None, on_episode=lambda _: bar.update())
        finally:
            for env in envs:
                env.close()
    else:
        env = make_eval_env(policy, task, horizon, video, fast)
        runner = PolicyRunner(policy)
        episodes, clips = [], {}
        for seed in tqdm(seeds, desc=f"eval {task}", unit="ep", disable=not progress, leave=False):
            frames: list[np.ndarray] | None = [] if seed in video_seeds else None
            episodes.append(rollout(env, runner, seed, frames))
            if frames:
                clips[seed] = frames
        env.close()
    videos = []
    outcome = {e["seed"]: e["success"] for e in episodes}
    for seed, frames in sorted(clips.items()):
        if frames:
            path = Path(video_dir) / f"{task}_seed{seed}_{'success' if outcome[seed] else 'fail'}.mp4"
            _write_video(path, frames)
            videos.append(str(path))
    return episodes, videos


def _worker(args: tuple) -> tuple[list[dict[str, Any]], list[str]]:
    checkpoint, task, seeds, horizon, video_dir, video_seeds, fast, batch = args
    torch.set_num_threads(1)
    policy, _ = load_policy(checkpoint)
    return _run_seeds(policy, task, seeds, horizon, video_dir, video_seeds, progress=False, fast=fast, batch=batch)


def _process_map(worker: Callable[[tuple], Any], jobs: list[tuple]) -> list[Any]:
    pool = mp.get_context("spawn").Pool(len(jobs), initializer=die_with_parent, initargs=(os.getpid(),))
    try:
        return pool.map(worker, jobs)
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.close()  # workers exit on their own: terminate() would leak their semaphores
        pool.join()


def evaluate(checkpoint: str | Path, task: str | None = None, n: int = 50, seed: int = EVAL_SEED_BASE,
             horizon: int | None = None, workers: int = 1, video_dir: str | Path | None = None,
             videos: int = 3, progress: bool = True, rollouts: Rollouts | None = None,
             fast: bool = True, batch: int = 1) -> EvalResult:
    """Roll out the checkpoint's policy on ``n`` seeds (``seed``..``seed+n-1``), in ``workers``
    local processes, or as ``rollouts`` says (which then sets the workers).

    The result does not depend on where rollouts run: each episode is seeded by its own seed.
    ``fast=False`` steps stock robosuite instead of olaf's fast path (the same numbers, slower).
    ``batch`` > 1 steps that many environments per worker and computes their actions in shared
    forward passes (:class:`olaf.policies.runner.BatchedRunner`): faster for the transformer
    policy; every ``batch`` >= 2 gives the same results (not depending on the workers either),
    which differ at round-off from ``batch=1``'s (one-row inference): compare methods at one side.
    """
    if n < 1:
        raise OlafError(f"n must be >= 1, got {n}")
    if batch < 1:
        raise OlafError(f"batch must be >= 1, got {batch}")
    rollouts = rollouts or Rollouts(workers)
    workers = rollouts.workers
    policy, info = load_policy(checkpoint)
    task = task or info.task
    check_task(info, task)
    seeds = list(range(seed, seed + n))
    video_seeds = set(seeds[:videos]) if video_dir is not None else set()
    if video_dir is not None:
        Path(video_dir).mkdir(parents=True, exist_ok=True)
    start = time.time()
    vdir = None if video_dir is None else str(video_dir)
    if workers == 1:
        episodes, written = _run_seeds(policy, task, seeds, horizon, vdir, video_seeds, progress, fast, batch)
    else:
        chunks = [seeds[i::workers] for i in range(workers)]
        jobs = [(str(Path(checkpoint).resolve()), task, c, horizon, vdir, video_seeds, fast, batch)
                for c in chunks if c]
        parts = (rollouts.map or _process_map)(_worker, jobs)
        episodes = sorted((e for part, _ in parts for e in part), key=lambda e: e["seed"])
        written = sorted(v for _, vs in parts for v in vs)
    return EvalResult(
        task=task,
        n=n,
        successes=sum(e["success"] for e in episodes),
        mean_length=float(np.mean([e["length"] for e in episodes])),
        seconds=time.time() - start,
        episodes=episodes,
        videos=written,
    )
