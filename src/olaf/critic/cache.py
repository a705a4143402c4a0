"""The critic's answer cache and ledger.

Answers are cached on disk keyed by a hash of the model, the messages and the sampling
parameters, so rerunning a relabel costs no calls. One JSON file per answer, written
atomically. The ledger counts what a run cost.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from olaf.files import atomic_write

DEFAULT_CACHE = Path(os.environ.get("OLAF_CACHE", Path.home() / ".cache" / "olaf")) / "critic"


def cache_key(payload: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, ensure_ascii=False).encode()).hexdigest()


class Cache:
    """``get``/``put`` JSON answers by key; ``directory=None`` disables caching."""

    def __init__(self, directory: str | Path | None = DEFAULT_CACHE) -> None:
        self.directory = Path(directory) if directory is not None else None

    def _path(self, key: str) -> Path:
        assert self.directory is not None
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str) -> dict[str, Any] | None:
        if self.directory is None:
            return None
        path = self._path(key)
        try:
            return json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            return None  # missing or damaged: recompute

    def put(self, key: str, value: dict[str, Any]) -> None:
        if self.directory is None:
            return
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(path) as tmp:
            tmp.write_text(json.dumps(value, ensure_ascii=False))


@dataclass
class Ledger:
    """What the critic cost in one run."""

    queries: int = 0  # relabel queries (one per stop in basic mode, one per step in full mode)
    calls: int = 0  # model calls actually made (cache misses)
    cache_hits: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    transport_retries: int = 0
    format_retries: int = 0
    failures: int = 0
    seconds: float = 0.0

    def add(self, other: Ledger) -> None:
        for name, value in asdict(other).items():
            setattr(self, name, getattr(self, name) + value)

    def text(self) -> str:
        return (f"{self.queries} queries: {self.calls} calls, {self.cache_hits} cache hits, "
                f"{self.prompt_tokens}+{self.completion_tokens} tokens, {self.transport_retries} transport "
                f"and {self.format_retries} format retries, {self.failures} failures, {self.seconds:.1f} s")
