"""Where an experiment's jobs run: local processes (default) or a Ray cluster.

An executor runs one phase of jobs (stages that do not depend on each other) and returns when
all have finished. A failed job does not stop the others; after the phase the failures are
raised together, and a rerun redoes only the jobs without a marker.

``ray``: one Ray task per job, and inside each cell the evaluation rollouts fanned out as Ray
tasks. On a multi-node cluster the results folder must be on storage every node sees.
"""

from __future__ import annotations

import multiprocessing as mp
import time
import traceback
from collections.abc import Callable
from typing import Any

from tqdm import tqdm

from olaf.errors import OlafError
from olaf.registry import Registry

EXECUTORS = Registry("executor", {"local": "olaf.executors:LocalExecutor", "ray": "olaf.executors:RayExecutor"})
RAY_EVAL_CHUNKS = 4  # Ray tasks per evaluation


def _guarded(fn: Callable[..., dict[str, Any]], config: dict[str, Any], out: str, job: Any, progress: bool,
             setup: Callable[[], None] | None = None) -> dict[str, Any]:
    """Run a job; an error comes back as a result (with its message), not as a dead pool."""
    import torch

    torch.set_num_threads(1)
    if setup is not None:
        setup()
    try:
        return fn(config, out, job, progress)
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 - reported with the job's name after the phase
        return {"stage": job.label, "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}


def _call(args: tuple) -> dict[str, Any]:
    return _guarded(*args)


def _line(result: dict[str, Any]) -> str:
    if "error" in result:
        return f"  failed   {result['stage']}: {result['error']}"
    what = "skipped " if result.get("skipped") else "finished"
    score = ""
    if "best_success_rate" in result:
        score = f": best success {result['best_success_rate']:.0%} (epoch {result['best_epoch']})"
    elif "success_rate" in result:
        score = f": success {result['success_rate']:.0%}"
    elif "relabeled_steps" in result:
        score = f": {result['relabeled_steps']} steps relabeled, {result['failed_stops']} failed relabels"
    elif "episodes" in result:
        score = f": {result['episodes']} episodes, {result['stops']} stops"
    return f"  {what} {result['stage']}{score} ({result.get('seconds', 0):.0f} s)"


class _Phase:
    """Progress and failures of one phase."""

    def __init__(self, jobs: list, progress: bool) -> None:
        kinds = sorted({job.kind for job in jobs})
        self.bar = tqdm(total=len(jobs), desc=f"{'/'.join(kinds)} jobs", unit="job", disable=not progress)
        self.progress = progress
        self.failures: list[dict[str, Any]] = []
        self.start = time.time()

    def done(self, result: dict[str, Any]) -> None:
        if "error" in result:
            self.failures.append(result)
        if self.progress:
            tqdm.write(_line(result))
        self.bar.update(1)

    def finish(self) -> None:
        self.bar.close()
        if self.failures:
            detail = "\n".join(f"- {f['stage']}: {f['error']}" for f in self.failures)
            last = self.failures[0]["traceback"].strip().splitlines()[-3:]
            raise OlafError(f"{len(self.failures)} job(s) failed (finished ones are kept; rerun to retry):\n"
                            f"{detail}\nfirst failure's traceback ends:\n" + "\n".join(last))


class LocalExecutor:
    """Jobs in ``workers`` spawned processes (``workers`` = 1: in this process, with inner progress bars)."""

    def __init__(self, workers: int = 2, address: str | None = None) -> None:
        if workers < 1:
            raise OlafError(f"workers must be >= 1, got {workers}")
        if address:
            raise OlafError("--address is for --executor ray")
        self.workers = workers

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def run(self, fn: Callable, config: dict[str, Any], out: str, jobs: list, progress: bool = True) -> None:
        if not jobs:
            return
        phase = _Phase(jobs, progress)
        if self.workers == 1 or len(jobs) == 1:
            for job in jobs:
                phase.done(_guarded(fn, config, out, job, progress))
        else:
            pool = mp.get_context("spawn").Pool(min(self.workers, len(jobs)))
            try:
                for result in pool.imap_unordered(_call, [(fn, config, out, job, False) for job in jobs]):
                    phase.done(result)
            except BaseException:
                pool.terminate()
                raise
            finally:
                pool.close()
                pool.join()
        phase.finish()


def _ray_setup() -> None:
    """Inside a Ray task: evaluation rollouts become Ray tasks too."""
    import ray

    from olaf import stages
    from olaf.evaluate import set_rollout_map

    remote = ray.remote(num_cpus=1)(_ray_rollouts)
    stages.EVAL_WORKERS = RAY_EVAL_CHUNKS
    set_rollout_map(lambda worker, jobs: ray.get([remote.remote(worker, job) for job in jobs]))


def _ray_rollouts(worker: Callable[[tuple], Any], job: tuple) -> Any:
    import torch

    torch.set_num_threads(1)
    return worker(job)


class RayExecutor:
    """Jobs as Ray tasks on a cluster (``address``) or on a local Ray instance with ``workers`` CPUs."""

    def __init__(self, workers: int = 2, address: str | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise OlafError("--executor ray needs the 'ray' extra: pip install 'olaf[ray]'") from None
        self.ray = ray
        self.workers = workers
        self.address = address
        self.started = False

    def __enter__(self) -> RayExecutor:
        if not self.ray.is_initialized():
            kwargs: dict[str, Any] = {"address": self.address} if self.address else {"num_cpus": self.workers}
            try:
                self.ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise OlafError(f"could not start or reach Ray ({self.address or 'local'}): {exc}") from None
            self.started = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self.started:
            self.ray.shutdown()

    def run(self, fn: Callable, config: dict[str, Any], out: str, jobs: list, progress: bool = True) -> None:
        if not jobs:
            return
        phase = _Phase(jobs, progress)
        remote = self.ray.remote(num_cpus=1)(_guarded)
        pending = [remote.remote(fn, config, out, job, False, _ray_setup) for job in jobs]
        while pending:
            ready, pending = self.ray.wait(pending, num_returns=1)
            phase.done(self.ray.get(ready[0]))
        phase.finish()


def make_executor(name: str, workers: int = 2, address: str | None = None) -> Any:
    return EXECUTORS.load(name)(workers=workers, address=address)
