"""Atomic file writes: write beside the target, then rename over it, so a reader (or a crash)
never sees a half-written file. The temporary file is created exclusively under a fresh name, so
a file or symlink planted beside the target is never written through."""

from __future__ import annotations

import contextlib
import json
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def exclusive_temp(path: str | Path, suffix: str = ".tmp") -> Path:
    """A new, empty file beside ``path`` under a name nothing else has (``O_CREAT | O_EXCL``: never
    an existing file, never through a symlink), with the permissions a new file gets."""
    path = Path(path)
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}{suffix}")
        try:
            os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY | getattr(os, "O_NOFOLLOW", 0), 0o666))
        except FileExistsError:
            continue
        return tmp


@contextlib.contextmanager
def atomic_write(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success it replaces ``path``, on error it is removed."""
    path = Path(path)
    tmp = exclusive_temp(path)
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)


def write_json(path: str | Path, data: Any) -> None:
    """``data`` as indented JSON at ``path`` (parents created), written atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=str))
