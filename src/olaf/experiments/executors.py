"""Where an experiment's jobs run: local processes (default) or a Ray cluster.

An executor runs a plan's jobs, each as soon as the stages it needs have finished, and returns
when all have. A failed job does not stop the others (only those that need it); at the end the
failures are raised together, and a rerun redoes only the jobs without a marker.

``ray``: one Ray task per job, and inside each cell the evaluation rollouts fanned out as Ray
tasks. On a multi-node cluster the results folder must be on storage every node sees.
"""

from __future__ import annotations

import io
import multiprocessing as mp
import os
import re
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tqdm import tqdm

from olaf.errors import OlafError
from olaf.evaluate import Rollouts
from olaf.files import atomic_write
from olaf.registry import Registry
from olaf.signals import die_with_parent

EXECUTORS = Registry("executor", {"local": "olaf.experiments.executors:LocalExecutor",
                                  "ray": "olaf.experiments.executors:RayExecutor"})
RAY_EVAL_CHUNKS = 4  # Ray tasks per evaluation


STATUS_INTERVAL = 0.5  # seconds between a worker's status-file updates


def status_name(label: str) -> str:
    """A job's status / log file name, from its label ("can/seed0/pretrain" -> "can-seed0-pretrain")."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", label).strip("-")


class _StatusStream(io.TextIOBase):
    """A worker's stderr: everything goes to the job's log file, and the latest progress-bar line
    (text after the last carriage return or newline) to its status file, which the parent shows."""

    def __init__(self, log: Path, status: Path) -> None:
        self.log = open(log, "a", encoding="utf-8")  # noqa: SIM115 - closed by close()
        self.status = status
        self.written = 0.0

    def write(self, text: str) -> int:
        self.log.write(text)
        parts = [p.strip() for p in re.split(r"[\r\n]", text) if p.strip()]
        now = time.monotonic()
        if parts and now - self.written >= STATUS_INTERVAL:
            self.written = now
            with atomic_write(self.status) as tmp:
                tmp.write_text(parts[-1], encoding="utf-8")
        return len(text)

    def flush(self) -> None:
        if not self.log.closed:
            self.log.flush()

    def isatty(self) -> bool:
        return False

    def close(self) -> None:
        self.log.close()
        self.status.unlink(missing_ok=True)
        super().close()


def _guarded(fn: Callable[..., dict[str, Any]], config: dict[str, Any], out: str, job: Any, progress: bool,
             setup: Callable[[], Rollouts] | None = None, status_dir: str | None = None) -> dict[str, Any]:
    """Run a job as ``fn(config, out, job, progress, rollouts)``, rollouts from ``setup`` (default: in
    this process); an error comes back as a result (with its message), not as a dead pool. With
    ``status_dir`` (a worker process) its progress bars run and write, with the rest of its stderr,
    to ``<status_dir>/<job>.log``, their latest line to ``<job>.status`` for the parent to show."""
    import torch

    torch.set_num_threads(1)
    rollouts = setup() if setup is not None else Rollouts()
    stream, stderr = None, sys.stderr
    if status_dir is not None:
        name = status_name(job.label)
        stream = _StatusStream(Path(status_dir) / f"{name}.log", Path(status_dir) / f"{name}.status")
        sys.stderr, progress = stream, True
    try:
        return fn(config, out, job, progress, rollouts)
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 - reported with the job's name after the phase
        return {"stage": job.label, "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}
    finally:
        if stream is not None:
            sys.stderr = stderr
            stream.close()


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


class _Scheduler:
    """Starts each job once its dependencies have finished, at most ``slots`` at a time; a job
    whose dependency failed is not started. Shows progress and raises the failures at the end."""

    def __init__(self, jobs: list, slots: int, progress: bool) -> None:
        self.jobs = list(jobs)
        self.slots = slots
        self.progress = progress
        self.finished: set[str] = set()
        self.failed: set[str] = set()
        self.failures: list[dict[str, Any]] = []
        self.bar = tqdm(total=len(jobs), desc="jobs", unit="job", disable=not progress)
        self.lines: list[tqdm] = []  # one status line per running job, under the jobs bar

    def show(self, running: list[Any], status_dir: Path) -> None:
        """Each running job's own progress (its latest bar line, from its status file)."""
        if not self.progress:
            return
        while len(self.lines) < len(running):
            self.lines.append(tqdm(total=0, position=len(self.lines) + 1, bar_format="{desc}", leave=False))
        for i, bar in enumerate(self.lines):
            text = ""
            if i < len(running):
                path = status_dir / f"{status_name(running[i].label)}.status"
                try:
                    text = path.read_text(encoding="utf-8")
                except OSError:
                    text = ""
                text = f"  {running[i].label}: {text or 'starting'}"
            bar.set_description_str(text[:160], refresh=True)

    def ready(self, running: int) -> list:
        """Jobs that may start now (removed from the waiting list)."""
        out = []
        for job in list(self.jobs):
            if running + len(out) >= self.slots:
                break
            if any(d in self.failed for d in job.deps):
                self.jobs.remove(job)
                self.failed.add(job.label)
                self.done({"stage": job.label, "error": "not started: a stage it needs failed", "traceback": ""})
            elif all(d in self.finished for d in job.deps):
                self.jobs.remove(job)
                out.append(job)
        return out

    def done(self, result: dict[str, Any]) -> None:
        if "error" in result:
            self.failed.add(result["stage"])
            self.failures.append(result)
        else:
            self.finished.add(result["stage"])
        if self.progress:
            tqdm.write(_line(result))
        self.bar.update(1)

    def finish(self) -> None:
        for bar in self.lines:
            bar.close()
        self.bar.close()
        if self.jobs:  # unreachable with a plan's dependencies; says so rather than hanging
            raise OlafError(f"{len(self.jobs)} job(s) wait on stages outside the plan: {self.jobs[0].deps}")
        if self.failures:
            detail = "\n".join(f"- {f['stage']}: {f['error']}" for f in self.failures)
            trace = next((f["traceback"] for f in self.failures if f["traceback"]), "")
            last = trace.strip().splitlines()[-3:]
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
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        scheduler = _Scheduler(jobs, self.workers, progress)
        if self.workers == 1:
            while batch := scheduler.ready(0):
                scheduler.done(_guarded(fn, config, out, batch[0], progress))
            scheduler.finish()
            return
        pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"), initializer=die_with_parent,
                                   initargs=(os.getpid(),))
        running: dict[Any, Any] = {}
        status_dir = Path(out) / "logs"  # each job's stderr and progress line, shown under the jobs bar
        if progress:
            status_dir.mkdir(parents=True, exist_ok=True)
        try:
            while True:
                for job in scheduler.ready(len(running)):
                    running[pool.submit(_guarded, fn, config, out, job, False, None,
                                        str(status_dir) if progress else None)] = job
                if not running:
                    break
                finished, _ = wait(running, timeout=1.0, return_when=FIRST_COMPLETED)
                scheduler.show(list(running.values()), status_dir)
                for future in finished:
                    job = running.pop(future)
                    try:
                        scheduler.done(future.result())
                    except Exception as exc:  # noqa: BLE001 - a worker died (killed, out of memory)
                        scheduler.done({"stage": job.label, "error": f"worker died: {exc!r}", "traceback": ""})
        except BaseException:
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()  # Ctrl-C: do not leave orphaned workers running
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        scheduler.finish()


def _ray_setup() -> Rollouts:
    """Inside a Ray task: evaluation rollouts become Ray tasks too."""
    import ray

    remote = ray.remote(num_cpus=1)(_ray_rollouts)
    return Rollouts(RAY_EVAL_CHUNKS, lambda worker, jobs: ray.get([remote.remote(worker, job) for job in jobs]),
                    backend="ray")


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
        slots = int(self.ray.cluster_resources().get("CPU", self.workers))
        scheduler = _Scheduler(jobs, slots, progress)
        remote = self.ray.remote(num_cpus=1)(_guarded)
        running: dict[Any, Any] = {}
        while True:
            for job in scheduler.ready(len(running)):
                running[remote.remote(fn, config, out, job, False, _ray_setup)] = job
            if not running:
                break
            ready, _ = self.ray.wait(list(running), num_returns=1)
            job = running.pop(ready[0])
            try:
                scheduler.done(self.ray.get(ready[0]))
            except Exception as exc:  # noqa: BLE001 - the task's worker died
                scheduler.done({"stage": job.label, "error": f"Ray task died: {exc!r}", "traceback": ""})
        scheduler.finish()


def make_executor(name: str, workers: int = 2, address: str | None = None) -> Any:
    return EXECUTORS.load(name)(workers=workers, address=address)
