"""The terminal front end (`olaf interact --user keyboard`), driven through tmux."""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from olaf.data.hdf5 import iter_episodes


def _tmux(*args: str) -> str:
    return subprocess.run(["tmux", *args], capture_output=True, text=True, check=True).stdout


@pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux")
def test_keyboard_session_in_tmux(can_policy: Path, tmp_path: Path) -> None:
    out = tmp_path / "kb.hdf5"
    session = f"olaf{time.time_ns()}"
    command = (f"{sys.executable} -m olaf.cli interact --task can --policy {can_policy} --user keyboard --n 1 "
               f"--max-stops 2 --readback keyword --out {out}; echo EXIT=$?; sleep 60")
    _tmux("new-session", "-d", "-s", session, "-x", "200", "-y", "50", command)

    def screen() -> str:
        return _tmux("capture-pane", "-p", "-t", session)

    def until(text: str, seconds: float = 90) -> None:
        deadline = time.time() + seconds
        while text not in screen():
            if time.time() > deadline:
                raise AssertionError(f"{text!r} never appeared:\n{screen()}")
            time.sleep(0.1)

    try:
        until("press Enter to start")
        _tmux("send-keys", "-t", session, "Enter")
        until("press space to stop")
        time.sleep(1.5)
        _tmux("send-keys", "-t", session, " ")
        until("correction>")
        _tmux("send-keys", "-t", session, "Move to your right, the can is there.", "Enter")
        until("take over")
        _tmux("send-keys", "-t", session, "y", "Enter")
        # the read-back: what the critic made of it, and the relabel it will give, before it is used
        until("use it?")
        assert "read as: right, keep the gripper. relabel: -y (right) by 0.2" in screen(), screen()
        _tmux("send-keys", "-t", session, "Enter")
        until("you drive")
        for _ in range(3):
            _tmux("send-keys", "-t", session, "d")
            time.sleep(0.2)
        _tmux("send-keys", "-t", session, "x")
        until("EXIT=0", 60)
    finally:
        subprocess.run(["tmux", "kill-session", "-t", session], capture_output=True)
    (name, episode), = list(iter_episodes(out))
    table = episode.tables["corrections"]
    assert list(table["text"]) == ["Move to your right, the can is there."]
    assert [r["intent"] for r in episode.attrs["readbacks"]] == ["right, keep the gripper"]
    stop = int(table["step"][0])
    labels, modes = episode.extras["intv_labels"], episode.action_modes
    assert (labels[max(0, stop - 15):stop] == -10).all() and modes[stop] == 1
    driven = episode.actions[modes == 1]
    assert np.any(driven[:, 1] < 0) and not np.any(driven[:, 1] > 0)  # 'd': the robot's right only
