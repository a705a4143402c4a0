from __future__ import annotations

from pathlib import Path

import numpy as np

from olaf.data.episode import EpisodeRecorder
from olaf.data.hdf5 import check_output_path, iter_episodes
from olaf.data.recording import recording
from olaf.data.schema import ActionMode
from olaf.signals import Terminated


def _episode(seed: int):
    recorder = EpisodeRecorder()
    for t in range(3):
        obs = {"object": np.full(2, t, dtype=np.float64)}
        recorder.add(obs, np.zeros(4), np.zeros(7), 0.0, obs, t == 2, ActionMode.DEMO)
    return recorder.finish({"seed": seed, "success": True, "source": "expert"})


def test_ctrl_c_and_sigterm_end_a_recording_quietly_and_keep_what_was_added(tmp_path: Path) -> None:
    for stop in (KeyboardInterrupt, Terminated):
        out = check_output_path(tmp_path / f"{stop.__name__}.hdf5", overwrite=False)
        with recording(out, {"env_name": "x"}, {}, progress=False) as rec:
            rec.add(_episode(0))
            rec.add(_episode(1))
            raise stop()
        assert rec.interrupted and len(rec) == 2
        assert [e.attrs["seed"] for _, e in iter_episodes(out)] == [0, 1]


def test_other_errors_propagate_with_the_episodes_kept(tmp_path: Path) -> None:
    out = tmp_path / "err.hdf5"
    try:
        with recording(out, {"env_name": "x"}, {}, progress=False) as rec:
            rec.add(_episode(7))
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    else:
        raise AssertionError("the error was swallowed")
    assert not rec.interrupted
    assert [e.attrs["seed"] for _, e in iter_episodes(out)] == [7]
