"""The recording loop every verb that writes episodes shares (demo collection, interaction, relabeling,
the page): a dataset writer, a progress bar, SIGTERM handled like Ctrl-C, and an interrupted flag.

    out = check_output_path(out, overwrite)          # fail before anything is built
    with recording(out, env_args, attrs, total=n, desc="interact can", unit="ep") as rec:
        for ...:
            rec.add(episode)                             # on disk as soon as it is added
    rec.interrupted                                      # Ctrl-C / SIGTERM ended it early

Ctrl-C or SIGTERM inside the block ends it quietly (``interrupted`` is set); any other error
propagates. Either way every added episode stays in a valid dataset, marked incomplete (data
attr ``olaf_incomplete``, with the reason) so that ``validate`` and ``train`` can tell.

A full disk is met before HDF5 meets it: HDF5 left with a failed write cannot close its file
(the process crashes), so each episode is written only while its folder has room for it and for
the final file; else :class:`DiskFull` ends the block, and the finished episodes are kept.
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from olaf.data.episode import Episode
from olaf.data.hdf5 import DatasetWriter
from olaf.data.schema import episode_name
from olaf.errors import OlafError
from olaf.signals import Terminated, stop_on_sigterm

SPARE_BYTES = 1 << 20  # left free beside the estimate (the index file, HDF5's own bookkeeping)
DATASET_OVERHEAD = 8192  # bytes of HDF5 headers per stored array, at most


class DiskFull(OlafError):
    """The output's folder has no room for the next episode (and the final file)."""


def episode_bytes(episode: Episode) -> int:
    """At most how many bytes ``episode`` takes as a shard (every array stored uncompressed)."""
    arrays = [*episode.obs.values(), *episode.next_obs.values(), episode.actions, episode.rewards, episode.dones,
              episode.states, episode.action_modes, *episode.extras.values()]
    size = sum(np.asarray(a).nbytes for a in arrays) + DATASET_OVERHEAD * len(arrays)
    for columns in episode.tables.values():
        for column in columns.values():
            column = np.asarray(column)
            size += DATASET_OVERHEAD + (sum(len(str(v).encode()) + 16 for v in column.ravel())
                                        if column.dtype.kind in "UO" else column.nbytes)
    return size + DATASET_OVERHEAD * (len(episode.attrs) + 4)


@dataclass
class Recording:
    writer: DatasetWriter
    bar: tqdm
    interrupted: bool = False
    ratio: float | None = None  # the largest stored / estimated size so far (compressed images take less)

    def add(self, episode: Episode) -> None:
        bound = episode_bytes(episode)
        self.check_room(bound)
        self.writer.add(episode)
        with contextlib.suppress(OSError):
            stored = (self.writer.parts / f"{episode_name(len(self.writer) - 1)}.hdf5").stat().st_size / bound
            self.ratio = stored if self.ratio is None else max(self.ratio, stored)

    def check_fold(self) -> None:
        """Raise :class:`DiskFull` unless the folder holds the final file (something else may have
        taken the room kept for it); the index and its shards are then left as they are, a valid
        dataset that ``olaf fold`` makes one file once there is room."""
        written = self._written()
        free = shutil.disk_usage(self.writer.path.parent).free
        if free < written + SPARE_BYTES:
            raise DiskFull(f"no room left in {self.writer.path.parent} to fold the {len(self.writer)} finished "
                           f"episodes into one file ({free / 1e6:.1f} MB free, about "
                           f"{(written + SPARE_BYTES) / 1e6:.1f} MB needed): they are kept in {self.writer.path} "
                           f"and {self.writer.parts.name}/; make room, then run: olaf fold {self.writer.path}")

    def _written(self) -> int:
        parts = self.writer.parts
        return sum(p.stat().st_size for p in parts.iterdir()) if parts.is_dir() else 0

    def check_room(self, bound: int) -> None:
        """Raise :class:`DiskFull` unless the folder holds the episode's shard and, beside the
        shards written so far, the final file that folds them in (each estimated from ``bound``)."""
        folder = self.writer.path.parent
        shard = int(bound * (1.0 if self.ratio is None else min(1.0, 1.5 * self.ratio))) + DATASET_OVERHEAD
        needed = 2 * shard + self._written() + SPARE_BYTES
        free = shutil.disk_usage(folder).free
        if free < needed:
            raise DiskFull(f"no room left in {folder} for episode {len(self.writer) + 1} ({free / 1e6:.1f} MB free, "
                           f"about {needed / 1e6:.1f} MB needed with the final file): stopped; the "
                           f"{len(self.writer)} finished episodes are kept in {self.writer.path}")

    def __len__(self) -> int:
        return len(self.writer)


@contextlib.contextmanager
def recording(out: Path, env_args: dict[str, Any], attrs: dict[str, Any], *, overwrite: bool = False,
              total: int | None = None, desc: str = "", unit: str = "ep",
              progress: bool = True) -> Iterator[Recording]:
    """Write episodes into ``out`` (checked by ``check_output_path`` beforehand)."""
    free = shutil.disk_usage(Path(out).parent).free
    if free < SPARE_BYTES:
        raise DiskFull(f"no room left in {Path(out).parent} ({free / 1e6:.1f} MB free): nothing written")
    writer = DatasetWriter(out, env_args, overwrite=overwrite, attrs=attrs)
    rec = Recording(writer, tqdm(total=total, desc=desc, unit=unit, disable=not progress))
    incomplete = None
    try:
        with stop_on_sigterm():
            yield rec
    except (KeyboardInterrupt, Terminated):
        rec.interrupted = True
        incomplete = f"interrupted (Ctrl-C or SIGTERM) after {len(writer)} episodes"
    except BaseException as exc:
        incomplete = f"stopped by an error after {len(writer)} episodes: {type(exc).__name__}: {exc}"[:500]
        raise
    finally:
        rec.bar.close()
        rec.check_fold()
        writer.close(incomplete=incomplete)
