"""A small explicit name -> entry-point registry with lazy imports.

Entry points are strings ``"package.module:Attribute"`` so that registering a task or a backend
costs nothing until it is used (robosuite, torch and LLM runtimes are heavy to import).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from typing import Any

from olaf.errors import OlafError


class Registry:
    """Maps names to lazily imported objects; unknown names fail with the list of known ones."""

    def __init__(self, kind: str, entries: dict[str, str] | None = None) -> None:
        self.kind = kind
        self._entries: dict[str, str] = dict(entries or {})

    def names(self) -> list[str]:
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def check(self, name: str) -> str:
        """Return ``name`` if it is registered, else raise an error listing the known names."""
        if name not in self._entries:
            raise OlafError(f"unknown {self.kind} {name!r}; known: {', '.join(self.names())}")
        return name

    def load(self, name: str) -> Any:
        module_name, attr = self._entries[self.check(name)].split(":")
        return getattr(importlib.import_module(module_name), attr)
