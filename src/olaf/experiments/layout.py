"""Every path of an experiment's results folder, in one place (the runner, stages, report and
demo ask it; none builds a path by hand)::

    <root>/config.json, runs.json, results.json, results.md, curves_<task>.png, critic_cache/
    <root>/sources.json                                   a pooled report: the folders it reads
    <root>/archive.json                                   an archive (olaf archive): results, no data
    <root>/<task>/seed<s>/<key>.done.json                 one marker per finished stage
    <root>/<task>/seed<s>/pretrain/demos.hdf5, policy/    the pretrain stage
    <root>/<task>/seed<s>/<key>.hdf5                      interaction sets and relabelings
    <root>/<task>/seed<s>/<key>.hdf5.critic.jsonl          a relabeling's audit log
    <root>/<task>/seed<s>/<method>/                       a cell's (first) training run
    <root>/<task>/seed<s>/<method>/run<j>/                a cell's training run j > 0 (retrain.train_runs)
    <root>/<task>/seed<s>/<method>/round<r>/              multi-round OLAF: interactions, relabeled, train/
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from olaf.experiments.plan import Stage


@dataclass(frozen=True)
class Layout:
    root: Path

    @property
    def config(self) -> Path:
        return self.root / "config.json"

    @property
    def results_json(self) -> Path:
        return self.root / "results.json"

    @property
    def results_md(self) -> Path:
        return self.root / "results.md"

    @property
    def runs(self) -> Path:
        """Every run (and resumed run) of the experiment: when, how long (the wall times add up)."""
        return self.root / "runs.json"

    def read_runs(self) -> list[dict[str, Any]]:
        if not self.runs.exists():
            return []
        try:
            return list(json.loads(self.runs.read_text()))
        except (json.JSONDecodeError, TypeError):
            return []

    @property
    def sources(self) -> Path:
        """A pooled report's folder: the experiment folders whose seeds it puts together."""
        return self.root / "sources.json"

    @property
    def archive_marker(self) -> Path:
        """An archive's mark (``olaf archive``): where it came from; its stages' files are not there."""
        return self.root / "archive.json"

    @property
    def critic_cache(self) -> Path:
        return self.root / "critic_cache"

    def curves(self, task: str) -> Path:
        return self.root / f"curves_{task}.png"

    def seed_dir(self, task: str, seed: int) -> Path:
        return self.root / task / f"seed{seed}"

    def done(self, stage: Stage) -> Path:
        return self.seed_dir(stage.task, stage.seed) / f"{stage.key}.done.json"

    def read_done(self, stage: Stage) -> dict[str, Any] | None:
        """A finished stage's marker, or None (no marker, or a broken one: redo the stage)."""
        path = self.done(stage)
        if not path.exists():
            return None
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError:
            return None  # a marker is written atomically; a broken one means redo the stage

    def pretrain_dir(self, task: str, seed: int) -> Path:
        return self.seed_dir(task, seed) / "pretrain"

    def demos(self, task: str, seed: int) -> Path:
        return self.pretrain_dir(task, seed) / "demos.hdf5"

    def pretrained_policy(self, task: str, seed: int) -> Path:
        return self.pretrain_dir(task, seed) / "policy"

    def dataset(self, task: str, seed: int, key: str) -> Path:
        """An interaction set or a relabeling, by its stage key."""
        return self.seed_dir(task, seed) / f"{key}.hdf5"

    def cell_dir(self, task: str, seed: int, method_slug: str) -> Path:
        return self.seed_dir(task, seed) / method_slug

    def train_run_dir(self, task: str, seed: int, method_slug: str, run: int) -> Path:
        """Where a cell's training run ``run`` trains: the cell's folder for run 0 (a one-run cell's
        place), ``run<j>/`` inside it for the others."""
        cell = self.cell_dir(task, seed, method_slug)
        return cell if run == 0 else cell / f"run{run}"

    def round_dir(self, task: str, seed: int, method_slug: str, round_index: int) -> Path:
        return self.cell_dir(task, seed, method_slug) / f"round{round_index}"

    def audits(self, task: str, seed: int) -> list[Path]:
        """The relabelings' audit logs of one (task, seed), by name."""
        return sorted(self.seed_dir(task, seed).glob("*relabel*.critic.jsonl"))


@dataclass(frozen=True)
class PooledLayout(Layout):
    """A report over several experiment folders that ran the same config on different seeds: its
    own root holds the pooled config and tables; each (task, seed) stage is read from its folder."""

    seed_sources: tuple[tuple[int, Layout], ...] = ()

    def _source(self, seed: int) -> Layout | None:
        return dict(self.seed_sources).get(seed)

    def read_done(self, stage: Stage) -> dict[str, Any] | None:
        source = self._source(stage.seed)
        return None if source is None else source.read_done(stage)

    def read_runs(self) -> list[dict[str, Any]]:
        folders = list(dict.fromkeys(layout.root for _, layout in self.seed_sources))
        return [run for root in folders for run in Layout(root).read_runs()]
