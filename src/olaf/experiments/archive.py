"""An experiment's results without its data: what ``olaf report`` and ``olaf compare`` read.

An experiment folder holds gigabytes of demos, interaction sets and checkpoints, and a scratch
disk may not keep them; its numbers live in a few hundred kilobytes of stage markers. An archive
copies the config, the run log and every finished stage's marker (compact JSON), so the tables,
the paired intervals and pooling with other folders are rebuilt from it long after the data is
gone::

    olaf archive runs/exp/table1_threading benchmarks/results/table1_threading
    olaf report benchmarks/results/table1_threading

An archive is never run into: its stages are marked finished but their files are not there, so
``olaf experiment`` refuses it (the original folder, or a new one, resumes the experiment).
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from olaf.errors import OlafError
from olaf.experiments.layout import Layout
from olaf.experiments.plan import plan
from olaf.experiments.report import load_saved_config


@dataclass(frozen=True)
class ArchiveSummary:
    out: Path
    stages: int
    missing: int
    bytes: int

    def text(self) -> str:
        unfinished = f", {self.missing} stage(s) not finished (not in it)" if self.missing else ""
        return f"{self.out}: {self.stages} finished stage(s), {self.bytes / 1024:.0f} KiB{unfinished}"


def is_archive(folder: str | Path) -> bool:
    return Layout(Path(folder)).archive_marker.exists()


def archive(folder: str | Path, out: str | Path) -> ArchiveSummary:
    """Copy ``folder``'s config, run log and finished stages' markers to ``out`` (a new folder,
    written beside it and then renamed, so an archive is never half written)."""
    source, out = Layout(Path(folder)), Path(out)
    config = load_saved_config(source.root)
    if source.sources.exists():
        raise OlafError(f"{source.root} is a pooled report: archive the folders it lists in "
                        f"{source.sources.name}, then pool the archives")
    if is_archive(source.root):
        raise OlafError(f"{source.root} is already an archive")
    if out.exists():
        raise OlafError(f"{out} exists: an archive is written to a new folder")
    if out.resolve().is_relative_to(source.root.resolve()):
        raise OlafError(f"{out} is inside {source.root}: write the archive elsewhere")
    stages = plan(config)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        target = Layout(tmp)
        tmp.mkdir(parents=True)
        shutil.copy2(source.config, target.config)
        if source.runs.exists():
            shutil.copy2(source.runs, target.runs)
        finished = 0
        for stage in stages:
            done = source.read_done(stage)
            if done is None:
                continue
            target.done(stage).parent.mkdir(parents=True, exist_ok=True)
            target.done(stage).write_text(json.dumps(done, separators=(",", ":")))
            finished += 1
        if not finished:
            raise OlafError(f"{source.root} has no finished stage to archive")
        marker = {"source": str(source.root.resolve()), "archived": time.strftime("%Y-%m-%dT%H:%M:%S"),
                  "stages": finished, "of": len(stages)}
        target.archive_marker.write_text(json.dumps(marker, indent=2) + "\n")
        size = sum(p.stat().st_size for p in tmp.rglob("*") if p.is_file())
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp.rename(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return ArchiveSummary(out, finished, len(stages) - finished, size)
