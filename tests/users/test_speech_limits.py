"""The speech upload's length is known before the recording is decoded whole: a small file that
holds an hour of sound costs neither the memory nor the time of decoding it."""

from __future__ import annotations

import io
import time
import tracemalloc

import numpy as np
import pytest

from olaf.errors import OlafError

av = pytest.importorskip("av")
from olaf.users import speech  # noqa: E402


def _flac(seconds: int, rate: int = 16000) -> bytes:
    """``seconds`` of silence as FLAC: an hour is well under the upload limit."""
    buffer = io.BytesIO()
    with av.open(buffer, "w", format="flac") as container:
        stream = container.add_stream("flac", rate=rate, layout="mono")
        for i in range(seconds):
            frame = av.AudioFrame.from_ndarray(np.zeros((1, rate), np.int16), format="s16", layout="mono")
            frame.rate, frame.pts = rate, i * rate
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode(None):
            container.mux(packet)
    return buffer.getvalue()


@pytest.fixture(scope="module")
def hour() -> bytes:
    data = _flac(3600)
    assert len(data) < speech.MAX_BYTES
    return data


def _cost(audio: bytes) -> tuple[OlafError, float, int]:
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(OlafError) as caught:
            speech.decode(audio)
        return caught.value, time.perf_counter() - start, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_long_recording_is_refused_from_its_header(hour: bytes) -> None:
    error, seconds, peak = _cost(hour)
    assert "3600.0 s long; at most 15 s" in str(error)
    assert peak < 20e6, f"{peak / 1e6:.0f} MB to refuse it"


def test_a_long_recording_without_a_declared_length_stops_at_the_limit(hour: bytes,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(speech, "declared_seconds", lambda container: None)  # as a browser's WebM
    error, seconds, peak = _cost(hour)
    assert "over 15.0 s long" in str(error)
    assert peak < 20e6, f"{peak / 1e6:.0f} MB to refuse it"  # an hour decoded whole is over 300 MB


def test_a_short_recording_decodes_to_its_samples() -> None:
    samples = speech.decode(_flac(2))
    assert samples.dtype == np.float32 and abs(len(samples) - 32000) < 1600 and not samples.any()
    with pytest.raises(OlafError, match="could not decode"):
        speech.decode(b"this is not audio at all" * 10)
