"""Worker processes end with their parent, even when it is killed with SIGKILL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

PARENT = """
import os, sys, time
from pathlib import Path

def work(job):
    folder, i = job
    (Path(folder) / f"{{i}}.pid").write_text(str(os.getpid()))
    time.sleep(120)
    return i

if __name__ == "__main__":
    if {kind!r} == "eval":
        from olaf.evaluate import _process_map
        _process_map(work, [({folder!r}, 0), ({folder!r}, 1)])
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        from olaf.signals import die_with_parent
        with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn"), initializer=die_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            list(pool.map(work, [({folder!r}, 0), ({folder!r}, 1)]))
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads process states from /proc")
@pytest.mark.parametrize("kind", ["eval", "executor"])
def test_workers_die_with_a_killed_parent(tmp_path: Path, kind: str) -> None:
    script = tmp_path / "parent.py"
    script.write_text(PARENT.format(kind=kind, folder=str(tmp_path)))
    parent = subprocess.Popen([sys.executable, str(script)], cwd=tmp_path)
    pids: list[int] = []
    try:
        deadline = time.time() + 120
        while len(pids) < 2 and time.time() < deadline:
            time.sleep(0.2)
            pids = [int(p.read_text()) for p in tmp_path.glob("*.pid") if p.read_text()]
        assert len(pids) == 2, "the workers did not start"
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(10)
        deadline = time.time() + 15
        while any(_alive(pid) for pid in pids) and time.time() < deadline:
            time.sleep(0.2)
        assert not any(_alive(pid) for pid in pids), f"orphaned workers {pids} outlived their killed parent"
    finally:
        for pid in pids:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        if parent.poll() is None:
            parent.kill()
