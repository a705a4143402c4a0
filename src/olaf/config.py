"""Helpers shared by olaf's config dataclasses: strict construction from dicts."""

from __future__ import annotations

from dataclasses import fields
from typing import Any, TypeVar

from olaf.errors import ConfigError

T = TypeVar("T")


def strict_from_dict(cls: type[T], data: dict[str, Any]) -> T:
    """Build a config dataclass from a dict; unknown keys are an error that lists the known ones."""
    known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    unknown = set(data) - known
    if unknown:
        raise ConfigError(f"unknown {cls.__name__} keys: {sorted(unknown)}; known: {sorted(known)}")
    return cls(**data)
