"""Shared fixtures: tiny datasets built in temporary directories."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from olaf.collect import CollectConfig, collect_demos


@pytest.fixture(autouse=True)
def _scheduling_unchanged():
    """No test may leave the test process at another scheduling policy: SVT-AV1 once left it at
    SCHED_FIFO 99, and the browser a later test started then starved the machine (CI hung)."""
    if not hasattr(os, "sched_getscheduler"):
        yield
        return
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    yield
    after = os.sched_getscheduler(0), os.sched_getparam(0)
    if after != before:
        os.sched_setscheduler(0, *before)  # so the tests after this one run as they should
        pytest.fail(f"the test changed this thread's scheduling policy from {before} to {after}")


@pytest.fixture(scope="session")
def can_demos(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two scripted-expert Can demos (low-dim)."""
    path = tmp_path_factory.mktemp("demos") / "can.hdf5"
    collect_demos(CollectConfig(task="can", n=2, seed=0), path, progress=False)
    return path


@pytest.fixture(scope="session")
def can_policy(can_demos: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny MLP-GMM trained briefly on the Can demos (a run folder)."""
    from olaf.train import TrainConfig, train

    out = tmp_path_factory.mktemp("runs") / "can_mlp"
    config = TrainConfig(data=[str(can_demos)], policy="mlp-gmm", preset="cpu",
                         policy_overrides={"hidden": [64, 64]}, epochs=1, steps_per_epoch=30)
    train(config, out, progress=False)
    return out


@pytest.fixture(scope="session")
def can_interactions(can_policy: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Simulated-user interaction episodes with the tiny Can policy (long feedback, K=15)."""
    from olaf.interact import InteractConfig, interact

    path = tmp_path_factory.mktemp("interactions") / "can.hdf5"
    interact(InteractConfig(task="can", policy=str(can_policy), n=4, k=15), path, progress=False)
    return path


@pytest.fixture(scope="session")
def speak():
    """``speak(text, path, voice="en-us", pad_seconds=0) -> bytes``: espeak-ng's recording of
    ``text`` as a WAV file (with trailing silence), for the speech tests."""
    import subprocess
    import wave

    def run(text: str, path: Path, voice: str = "en-us", pad_seconds: float = 0.0) -> bytes:
        subprocess.run(["espeak-ng", "-v", voice, "-w", str(path), text], check=True, capture_output=True)
        if pad_seconds:  # silence after the words
            with wave.open(str(path), "rb") as f:
                params, frames = f.getparams(), f.readframes(f.getnframes())
            with wave.open(str(path), "wb") as f:
                f.setparams(params)
                silence = b"\0" * (params.sampwidth * params.nchannels) * int(params.framerate * pad_seconds)
                f.writeframes(frames + silence)
        return path.read_bytes()

    return run
