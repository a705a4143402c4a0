"""Spoken corrections: offline Whisper tiny.en on espeak-ng recordings, and the limits."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from olaf.errors import OlafError
from olaf.users import speech

pytestmark = pytest.mark.skipif(shutil.which("espeak-ng") is None or not speech.available()[0],
                                reason="needs espeak-ng (apt) and the speech extra (pip install 'olaf[speech]')")


def test_model_is_the_pinned_file() -> None:
    import hashlib

    assert hashlib.sha256((speech.model_dir() / "model.bin").read_bytes()).hexdigest() == speech.MODEL_SHA256


def test_transcribes_a_spoken_correction(tmp_path: Path, speak) -> None:
    result = speech.Transcriber().transcribe(speak("Move to your left to get above the can.", tmp_path / "a.wav"))
    assert result.text.lower().strip(" .") == "move to your left to get above the can"
    assert 1.0 < result.audio_seconds < 5.0


def test_limits_are_refused_in_one_line(tmp_path: Path, speak) -> None:
    transcriber = speech.Transcriber()
    with pytest.raises(OlafError, match="at most 15 s"):
        transcriber.transcribe(speak("Move left.", tmp_path / "long.wav", pad_seconds=16))
    with pytest.raises(OlafError, match="bytes; at most"):
        transcriber.transcribe(b"\0" * (speech.MAX_BYTES + 1))
    with pytest.raises(OlafError, match="could not decode"):
        transcriber.transcribe(b"this is not audio at all" * 10)
    with pytest.raises(OlafError, match="empty"):
        transcriber.transcribe(b"")
