"""Run (or resume) an experiment: save its config, run the plan's stages on an executor, report.

A stage with a marker is never recomputed; one without is redone from scratch, except training,
which resumes from its ``last.pt``. Stages run as jobs on an executor (local processes by
default, or a Ray cluster), each as soon as the stages it needs have finished.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import fields
from pathlib import Path
from typing import Any

from olaf.critic.backends import check_options
from olaf.errors import OlafError
from olaf.experiments.archive import is_archive
from olaf.experiments.config import ExperimentConfig, MethodSpec, as_it_ran
from olaf.experiments.executors import make_executor
from olaf.experiments.layout import Layout
from olaf.experiments.plan import plan
from olaf.experiments.provenance import machine
from olaf.experiments.report import write_report
from olaf.experiments.stages import run_stage
from olaf.files import write_json

# a method's labels (its dataclass fields with compare=False, e.g. the paper's row it is printed
# beside): they change nothing a stage computes, so a folder resumes whatever they say
_METHOD_LABELS = frozenset(f.name for f in fields(MethodSpec) if not f.compare)


def _settings(config: dict[str, Any]) -> dict[str, Any]:
    """A config's dict without the methods' labels."""
    methods = config.get("methods")
    if not isinstance(methods, list):
        return config
    return config | {"methods": [{k: v for k, v in m.items() if k not in _METHOD_LABELS} if isinstance(m, dict)
                                 else m for m in methods]}


def save_config(config: ExperimentConfig, layout: Layout) -> None:
    """Write ``config.json``; a folder that has one must hold the same config (else start over elsewhere)."""
    path = layout.config
    current = json.loads(json.dumps(config.to_dict()))  # as JSON reads it back (tuples become lists)
    if path.exists():
        saved = json.loads(path.read_text())
        try:  # through the config class, each key added since at the value the folder ran with
            saved = json.loads(json.dumps(ExperimentConfig.from_dict(as_it_ran(saved)).to_dict()))
        except (ValueError, TypeError, OlafError):
            pass  # not a config this version reads: compared as it is, so the keys that differ are named
        saved, compared = _settings(saved), _settings(current)
        if saved != compared:
            changed = sorted(k for k in set(saved) | set(compared) if saved.get(k) != compared.get(k))
            raise OlafError(f"{path} holds a different experiment (keys {changed} differ); use another --out "
                            "or pass --overwrite to start over")
    write_json(path, current)


def run_experiment(config: ExperimentConfig, out: str | Path, executor: str = "local", workers: int = 2,
                   address: str | None = None, overwrite: bool = False, progress: bool = True) -> dict[str, Any]:
    """Run (or resume) the whole grid in ``out``; returns the aggregated results."""
    layout = Layout(Path(out))
    check_options(config.critic_options, "critic_options")  # before config.json copies them into the folder
    if is_archive(layout.root):  # its stages are marked finished but their data is not there
        raise OlafError(f"{layout.root} is an archive of results ({layout.archive_marker.name}): it holds no data "
                        "or policies to resume from; run into the original folder or a new --out")
    if overwrite and layout.root.exists():
        shutil.rmtree(layout.root)
    layout.root.mkdir(parents=True, exist_ok=True)
    save_config(config, layout)
    start = time.time()
    entry = {"started": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(start)), "started_at": start,
             "executor": executor, "workers": workers, "machine": machine()}
    jobs = plan(config)
    earlier = layout.read_runs()
    write_json(layout.runs, [*earlier, entry])  # recorded now, so a run killed before its end still counts
    if progress:
        cells = sum(job.kind == "cell" for job in jobs)
        print(f"experiment {config.name}: {len(config.tasks)} task(s) x {len(config.methods)} method(s) x "
              f"{len(config.seeds)} seed(s) = {cells} cells, {len(jobs)} jobs, on {executor} ({workers} workers)")
    try:
        with make_executor(executor, workers=workers, address=address) as pool:
            pool.run(run_stage, config.to_dict(), str(layout.root), jobs, progress=progress)
    finally:  # tables of whatever has finished, also after a failure or Ctrl-C
        write_json(layout.runs, [*earlier, entry | {"seconds": time.time() - start}])
        results = write_report(config, layout)
    return results
