"""Shared fixtures: tiny datasets built in temporary directories."""

from __future__ import annotations

from pathlib import Path

import pytest

from olaf.collect import CollectConfig, collect_demos


@pytest.fixture(scope="session")
def can_demos(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two scripted-expert Can demos (low-dim)."""
    path = tmp_path_factory.mktemp("demos") / "can.hdf5"
    collect_demos(CollectConfig(task="can", n=2, seed=0), path, progress=False)
    return path
