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
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from olaf.data.episode import Episode
from olaf.data.hdf5 import DatasetWriter
from olaf.signals import Terminated, stop_on_sigterm


@dataclass
class Recording:
    writer: DatasetWriter
    bar: tqdm
    interrupted: bool = False

    def add(self, episode: Episode) -> None:
        self.writer.add(episode)

    def __len__(self) -> int:
        return len(self.writer)


@contextlib.contextmanager
def recording(out: Path, env_args: dict[str, Any], attrs: dict[str, Any], *, overwrite: bool = False,
              total: int | None = None, desc: str = "", unit: str = "ep",
              progress: bool = True) -> Iterator[Recording]:
    """Write episodes into ``out`` (checked by ``check_output_path`` beforehand)."""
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
        writer.close(incomplete=incomplete)
