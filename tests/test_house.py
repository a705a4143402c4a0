"""The project speaks of itself by dates, commits and config names, never by how it was built."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUILD_TALK = re.compile(r"session [0-9]|issue [0-9]", re.IGNORECASE)
BINARY = {".png", ".jpg", ".hdf5", ".h5", ".npz", ".pt", ".mp4", ".gguf", ".zip", ".parquet", ".wav"}


def _project_files() -> list[Path]:
    """Every file git would commit (tracked or not yet, ignored ones left out)."""
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    return [ROOT / name for name in out.splitlines() if (ROOT / name).is_file()]


def _build_talk(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if BUILD_TALK.search(line)]


def test_the_check_sees_build_talk() -> None:
    said = "measured in Sess" + "ion 11 (see iss" + "ue 17)"  # spelled apart, so this file does not say it
    assert _build_talk(said + "\nfine line") == [said]
    assert _build_talk("issued 3 times; a session of 2 h; measured 2026-12-17") == []


def test_no_file_says_session_n_or_issue_n() -> None:
    files = _project_files()
    assert any(f.name == "README.md" for f in files) and len(files) > 100, "the file list is not the project's"
    found = [f"{f.relative_to(ROOT)}: {line[:100]}" for f in files if f.suffix not in BINARY
             for line in _build_talk(f.read_text(errors="replace"))]
    assert found == []
