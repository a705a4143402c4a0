"""A full disk: the finished episodes are kept, the command ends in one line (no crash, no HDF5
noise), a checkpoint that cannot be written leaves the last one alone."""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import subprocess
import sys
import uuid
from collections import namedtuple
from pathlib import Path

import numpy as np
import pytest

from olaf.data.episode import Episode
from olaf.data.hdf5 import iter_episodes
from olaf.data.recording import DiskFull, recording
from olaf.data.validate import check_dataset

Usage = namedtuple("Usage", "total used free")


def _episode(steps: int, seed: int) -> Episode:
    """A synthetic episode whose images do not compress (so its size on disk is its size)."""
    rng = np.random.default_rng(seed)
    obs = {"agentview_image": rng.integers(0, 256, (steps, 84, 84, 3), dtype=np.uint8),
           "robot0_eef_pos": rng.normal(size=(steps, 3))}
    return Episode(obs=obs, next_obs={k: v.copy() for k, v in obs.items()}, actions=rng.normal(size=(steps, 7)),
                   rewards=np.zeros(steps), dones=np.eye(1, steps, steps - 1).ravel(),
                   states=rng.normal(size=(steps, 10)), action_modes=np.zeros(steps, dtype=np.int64),
                   attrs={"seed": seed, "success": True})


ENV_ARGS = {"env_name": "PickPlaceCan", "type": 1, "env_kwargs": {}, "olaf": {"task": "can"}}


def test_a_disk_without_room_for_the_next_episode_stops_before_hdf5_writes(tmp_path: Path,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    import olaf.data.recording as rec_module

    out = tmp_path / "d.hdf5"
    episodes = [_episode(40, i) for i in range(5)]
    real = shutil.disk_usage

    def usage(path):  # room for about two episodes and the final file, whatever the real disk holds
        used = sum(p.stat().st_size for p in tmp_path.rglob("*") if p.is_file())
        return Usage(10**12, used, max(0, 9_000_000 - used)) if Path(path) == tmp_path else real(path)

    monkeypatch.setattr(rec_module.shutil, "disk_usage", usage)
    with pytest.raises(DiskFull, match=r"no room left .* the 2 finished episodes are kept"):
        with recording(out, ENV_ARGS, {}, progress=False) as rec:
            for episode in episodes:
                rec.add(episode)
    check_dataset(out)
    kept = list(iter_episodes(out))
    assert len(kept) == 2 and np.array_equal(kept[1][1].actions, episodes[1].actions)


def test_room_taken_from_the_final_file_leaves_the_index_and_its_shards(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    import olaf.data.recording as rec_module
    from olaf.data.hdf5 import fold_index

    out = tmp_path / "d.hdf5"
    free = {"bytes": 10**10}
    real = shutil.disk_usage
    monkeypatch.setattr(rec_module.shutil, "disk_usage",
                        lambda path: Usage(10**12, 0, free["bytes"]) if Path(path) == tmp_path else real(path))
    with pytest.raises(DiskFull, match="run: olaf fold"):
        with recording(out, ENV_ARGS, {}, progress=False) as rec:
            rec.add(_episode(10, 0))
            rec.add(_episode(10, 1))
            free["bytes"] = 100_000  # an audit log, another program: the room kept for the final file is gone
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert len(list(iter_episodes(out))) == 2  # the index reads the shards
    monkeypatch.undo()
    assert fold_index(out) == 2 and len(list(iter_episodes(out))) == 2


SCRIPT = """
import sys
import numpy as np
sys.path.insert(0, {tests!r})
from test_full_disk import ENV_ARGS, _episode
from olaf.data.recording import recording
try:
    with recording({out!r}, ENV_ARGS, {{}}, progress=False) as rec:
        for i in range(12):
            rec.add(_episode(40, i))
except Exception as exc:
    print(f"error: {{exc}}".splitlines()[0], file=sys.stderr)
    sys.exit(2)
"""


@contextlib.contextmanager
def _tiny_disk(tmp_path: Path, size: str) -> Path:
    """A tmpfs of ``size`` mounted in ``tmp_path`` (skips where this process may not mount one)."""
    folder = tmp_path / f"tiny-{uuid.uuid4().hex[:6]}"
    folder.mkdir()
    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("mounting a small tmpfs needs root")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def test_a_real_full_disk_keeps_the_finished_episodes_and_exits_in_one_line(tmp_path: Path) -> None:
    with _tiny_disk(tmp_path, "8m") as disk:
        out = disk / "d.hdf5"
        script = SCRIPT.format(tests=str(Path(__file__).parent), out=str(out))
        done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
        assert done.returncode == 2, (done.returncode, done.stderr[-2000:])
        assert done.stderr.count("\n") == 1 and "no room left" in done.stderr, done.stderr[-2000:]
        check_dataset(out)
        assert len(list(iter_episodes(out))) >= 1
        assert not list(disk.glob("*.parts")) and not list(disk.glob("*.tmp"))


def test_a_checkpoint_on_a_full_disk_is_one_line_and_keeps_the_last(can_policy: Path, tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    from olaf.errors import OlafError
    from olaf.policies.checkpoint import load_policy, save_checkpoint

    policy, info = load_policy(can_policy)
    path = tmp_path / "last.pt"
    save_checkpoint(path, policy, info.task, info.env_args)
    before = path.read_bytes()

    def full(self, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))

    monkeypatch.setattr(Path, "write_bytes", full)
    with pytest.raises(OlafError, match=f"cannot write the checkpoint {path}: No space left on device"):
        save_checkpoint(path, policy, info.task, info.env_args)
    monkeypatch.undo()
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["last.pt"]


@pytest.mark.slow
def test_collect_demos_with_cameras_on_a_full_disk(tmp_path: Path) -> None:
    with _tiny_disk(tmp_path, "40m") as disk:
        out = disk / "demos.hdf5"
        done = subprocess.run([sys.executable, "-m", "olaf.cli", "collect-demos", "--task", "can", "--n", "20",
                               "--cameras", "--out", str(out)], capture_output=True, text=True, timeout=900)
        lines = [line for line in done.stderr.splitlines() if "collect can" not in line]
        assert done.returncode == 2 and len(lines) == 1 and "no room left" in lines[0], done.stderr[-2000:]
        check_dataset(out)
        assert len(list(iter_episodes(out))) >= 1


def test_relabel_on_a_full_disk_is_one_line(can_interactions: Path, tmp_path: Path) -> None:
    with _tiny_disk(tmp_path, "200k") as disk:
        done = subprocess.run([sys.executable, "-m", "olaf.cli", "relabel", str(can_interactions), "--out",
                               str(disk / "r.hdf5"), "--critic", "keyword", "--no-cache"],
                              capture_output=True, text=True, timeout=300)
        lines = [line for line in done.stderr.splitlines() if "relabel (" not in line]
        assert done.returncode == 2 and len(lines) == 1 and "no room left" in lines[0], done.stderr[-2000:]
