from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from olaf.data.episode import Episode
from olaf.data.hdf5 import DatasetWriter, iter_episodes, open_dataset
from olaf.data.schema import SCHEMA_ATTR, SCHEMA_VERSION, ActionMode
from olaf.data.validate import check_dataset, validate_dataset
from olaf.errors import DatasetError, OlafError


def _episode(n: int = 5, seed: int = 0) -> Episode:
    rng = np.random.default_rng(seed)
    obs = {"robot0_eef_pos": rng.normal(size=(n, 3)), "object": rng.normal(size=(n, 10))}
    return Episode(
        obs=obs,
        next_obs={k: v + 1 for k, v in obs.items()},
        actions=rng.uniform(-1, 1, size=(n, 7)),
        rewards=np.zeros(n),
        dones=np.zeros(n, dtype=np.int64),
        states=rng.normal(size=(n, 20)),
        action_modes=np.full(n, int(ActionMode.DEMO), dtype=np.int8),
        attrs={"seed": seed, "success": True, "meta": {"k": [1, 2]}},
        extras={"intv_labels": np.array([0] * (n - 2) + [-10, -10], dtype=np.int64)},
        tables={"corrections": {"step": np.array([n]), "text": np.array(["Move to your left"], dtype=object),
                                "kind": np.array(["long"], dtype=object), "mistake": np.array(["drift"], dtype=object),
                                "intent": np.array(['{"axis": "y"}'], dtype=object), "onset": np.array([1]),
                                "delay": np.array([n - 1])}},
    )


ENV_ARGS = {"env_name": "PickPlaceCan", "env_type": 1, "env_kwargs": {"horizon": 300}}


def test_round_trip_keeps_every_array_and_attribute(tmp_path: Path) -> None:
    path = tmp_path / "d.hdf5"
    episodes = [_episode(5, 0), _episode(7, 1)]
    with DatasetWriter(path, ENV_ARGS) as writer:
        for episode in episodes:
            writer.add(episode)
    assert not (tmp_path / "d.hdf5.parts").exists()
    loaded = list(iter_episodes(path))
    assert [name for name, _ in loaded] == ["demo_0", "demo_1"]
    for (_, got), want in zip(loaded, episodes):
        for key in want.obs:
            np.testing.assert_array_equal(got.obs[key], want.obs[key])
            np.testing.assert_array_equal(got.next_obs[key], want.next_obs[key])
        for key in ("actions", "rewards", "dones", "states", "action_modes"):
            np.testing.assert_array_equal(getattr(got, key), getattr(want, key))
        np.testing.assert_array_equal(got.extras["intv_labels"], want.extras["intv_labels"])
        for column, values in want.tables["corrections"].items():
            assert list(got.tables["corrections"][column]) == list(values)
        assert got.attrs == want.attrs
    with h5py.File(path) as f:
        assert f.attrs[SCHEMA_ATTR] == SCHEMA_VERSION
        assert f["data"].attrs["total"] == 12
        stored = json.loads(f["data"].attrs["env_args"])
        assert {k: v for k, v in stored.items() if k != "env_version"} == {**ENV_ARGS, "type": 1}  # robomimic's name
        assert f["data/demo_1"].attrs["num_samples"] == 7
    assert check_dataset(path).samples == 12


def test_collected_demos_are_robomimic_layout(can_demos: Path) -> None:
    report = check_dataset(can_demos)
    assert report.episodes == 2
    with h5py.File(can_demos) as f:
        demo = f["data/demo_0"]
        n = demo.attrs["num_samples"]
        assert demo["actions"].shape == (n, 7)
        assert demo["obs/object"].shape[0] == n and demo["next_obs/object"].shape[0] == n
        assert set(demo["action_modes"][()]) == {int(ActionMode.DEMO)}
        assert demo["dones"][-1] == 1
        args = json.loads(f["data"].attrs["env_args"])
        assert args["env_name"] == "PickPlaceCan" and "controller_configs" in args["env_kwargs"]


def test_index_is_valid_after_every_episode_before_close(tmp_path: Path) -> None:
    path = tmp_path / "d.hdf5"
    writer = DatasetWriter(path, ENV_ARGS)
    assert validate_dataset(path).episodes == 0
    writer.add(_episode(4, 0))
    writer.add(_episode(6, 1))
    # As if the process were killed now: the file already holds both finished episodes.
    report = check_dataset(path)
    assert report.episodes == 2 and report.samples == 10
    assert report.incomplete == "the run writing it has not finished, or was killed"
    writer.close()
    assert check_dataset(path).samples == 10 and check_dataset(path).incomplete == ""


def test_a_kill_between_a_shard_and_its_index_loses_no_finished_episode(tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    from olaf.data.hdf5 import fold_index

    path = tmp_path / "d.hdf5"
    writer = DatasetWriter(path, ENV_ARGS)
    writer.add(_episode(4, 0))
    written = writer._write_index
    monkeypatch.setattr(writer, "_write_index", lambda: None)  # killed after the shard, before the index
    writer.add(_episode(6, 1))
    monkeypatch.setattr(writer, "_write_index", written)
    assert check_dataset(path).episodes == 1  # the index links the first only
    assert fold_index(path) == 2  # the finished shard is kept
    kept = list(iter_episodes(path))
    assert [len(e) for _, e in kept] == [4, 6] and check_dataset(path).samples == 10
    assert np.array_equal(kept[1][1].actions, _episode(6, 1).actions)


def test_writer_refuses_to_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "d.hdf5"
    path.write_bytes(b"x")
    with pytest.raises(OlafError, match="already exists; pass --overwrite"):
        DatasetWriter(path, ENV_ARGS)


def test_validate_rejects_a_truncated_file(can_demos: Path, tmp_path: Path) -> None:
    broken = tmp_path / "truncated.hdf5"
    data = can_demos.read_bytes()
    broken.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match="not a readable HDF5 file"):
        validate_dataset(broken)


def _copy(src: Path, dst: Path) -> Path:
    dst.write_bytes(src.read_bytes())
    return dst


def test_validate_names_a_missing_key(can_demos: Path, tmp_path: Path) -> None:
    path = _copy(can_demos, tmp_path / "missing.hdf5")
    with h5py.File(path, "a") as f:
        del f["data/demo_1/actions"]
    report = validate_dataset(path)
    assert not report.ok
    assert any("data/demo_1: missing actions" in p for p in report.problems), report.problems


def test_validate_names_a_nan_action(can_demos: Path, tmp_path: Path) -> None:
    path = _copy(can_demos, tmp_path / "nan.hdf5")
    with h5py.File(path, "a") as f:
        actions = f["data/demo_0/actions"]
        actions[3, 2] = np.nan
    with pytest.raises(DatasetError, match=r"data/demo_0/actions: non-finite value .* index \(3, 2\)"):
        check_dataset(path)


def test_validate_names_bad_labels_and_totals(can_demos: Path, tmp_path: Path) -> None:
    path = _copy(can_demos, tmp_path / "labels.hdf5")
    with h5py.File(path, "a") as f:
        f["data/demo_0/action_modes"][0] = 7
        f["data"].attrs["total"] = 1
    problems = validate_dataset(path).problems
    assert any("action_modes: invalid values [7]" in p for p in problems), problems


def test_validate_checks_interaction_labels(tmp_path: Path) -> None:
    path = tmp_path / "d.hdf5"
    with DatasetWriter(path, ENV_ARGS) as writer:
        writer.add(_episode(5, 0))
    assert validate_dataset(path).ok
    with h5py.File(path, "a") as f:
        f["data/demo_0/intv_labels"][0] = 3
        f["data/demo_0/corrections/step"][0] = 99
    problems = validate_dataset(path).problems
    assert any("intv_labels: invalid values [3]" in p for p in problems), problems
    assert any("corrections/step: values must be in [0, 5]" in p for p in problems), problems


def test_open_dataset_reports_missing_files(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="no such file"):
        open_dataset(tmp_path / "nope.hdf5")


def _collect_process(out: Path, n: int) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "olaf.cli", "collect-demos", "--task", "can", "--n", str(n), "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        # a run started in the background by a non-interactive shell inherits SIGINT ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _wait_for_episodes(out: Path, count: int, timeout: float = 120.0) -> None:
    deadline = time.time() + timeout
    parts = out.with_name(out.name + ".parts")
    while time.time() < deadline:
        if parts.exists() and len(list(parts.glob("demo_*.hdf5"))) >= count:
            return
        time.sleep(0.2)
    raise AssertionError(f"collection did not finish {count} episodes in {timeout} s")


def test_interrupted_collection_keeps_finished_demos(tmp_path: Path) -> None:
    out = tmp_path / "demos.hdf5"
    proc = _collect_process(out, n=50)
    _wait_for_episodes(out, 2)
    proc.send_signal(signal.SIGINT)
    stdout, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert "interrupted; kept" in stdout
    report = check_dataset(out)
    assert 2 <= report.episodes < 50
    assert report.incomplete.startswith("interrupted (Ctrl-C or SIGTERM) after")
    assert not out.with_name(out.name + ".parts").exists()


def test_killed_collection_leaves_a_valid_file(tmp_path: Path) -> None:
    out = tmp_path / "demos.hdf5"
    proc = _collect_process(out, n=50)
    _wait_for_episodes(out, 2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    report = check_dataset(out)  # the index links the shards that were finished (the kill may land
    assert report.episodes >= 1 and "killed" in report.incomplete  # after a shard, before its index)
    assert len(list(iter_episodes(out))) == report.episodes
    finished = len(list(out.with_name(out.name + ".parts").glob("demo_*.hdf5")))  # each renamed in complete
    assert finished >= 2 and finished in (report.episodes, report.episodes + 1)
    before = [e.actions for _, e in iter_episodes(out)]
    folded = subprocess.run([sys.executable, "-m", "olaf.cli", "fold", str(out)], capture_output=True, text=True,
                            timeout=60)
    assert folded.returncode == 0 and f"folded {finished} episodes" in folded.stdout  # every finished one
    assert not out.with_name(out.name + ".parts").exists()  # self-contained now
    moved = tmp_path / "elsewhere" / "demos.hdf5"
    moved.parent.mkdir()
    out.rename(moved)
    again = check_dataset(moved)
    assert again.episodes == finished and "stopped without finishing" in again.incomplete
    assert all(np.array_equal(a, e.actions) for a, (_, e) in zip(before, iter_episodes(moved)))


def test_interrupts_wait_for_the_write_to_finish() -> None:
    from olaf.data.hdf5 import _signals_deferred

    finished = False
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # even if started with SIGINT ignored
    with pytest.raises(KeyboardInterrupt):
        with _signals_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            finished = True
    signal.signal(signal.SIGINT, previous)
    assert finished


def test_an_altered_episode_fails_its_checksum(tmp_path: Path) -> None:
    path = tmp_path / "d.hdf5"
    with DatasetWriter(path, ENV_ARGS) as writer:
        writer.add(_episode(6, 0))
        writer.add(_episode(6, 1))
    assert check_dataset(path).episodes == 2
    with h5py.File(path, "a") as f:  # a valid HDF5 file, one value changed
        f["data/demo_1/actions"][2, 0] += 0.5
    problems = validate_dataset(path).problems
    assert problems == ["data/demo_1: checksum mismatch (the episode was altered or corrupted after it was written)"]


def test_mutated_files_are_flagged_in_one_line_never_a_traceback(can_demos: Path, tmp_path: Path) -> None:
    """Bounded fuzz (fixed seed): flip bytes in a real dataset; validate must flag it or say in one
    line that it cannot read it, and must never raise anything else."""
    original = can_demos.read_bytes()
    rng = np.random.default_rng(0)
    flagged = readable_ok = 0
    for trial in range(30):
        data = bytearray(original)
        count = 2000 if trial == 0 else int(rng.integers(1, 64))
        start = len(data) // 2 if trial == 0 else int(rng.integers(0, len(data) - count))
        for i in range(start, start + count):
            data[i] ^= 0xFF if trial == 0 else int(rng.integers(1, 256))
        path = tmp_path / f"m{trial}.hdf5"
        path.write_bytes(bytes(data))
        try:
            report = validate_dataset(path)
        except OlafError:
            flagged += 1
            continue
        if report.ok:
            readable_ok += 1
        else:
            flagged += 1
        if trial == 0:
            assert not report.ok, "2000 flipped bytes mid-file must not pass"
    print(f"\nvalidate fuzz: 30 mutated files, {flagged} flagged (one line), {readable_ok} read as valid")
    assert flagged + readable_ok == 30 and flagged >= 20, (flagged, readable_ok)


def test_bit_flips_in_a_file_with_filter_keys_never_raise_from_h5py(tmp_path: Path) -> None:
    """Single-byte flips anywhere in a small dataset with robomimic's mask/ group: a damaged
    structure (h5py's own RuntimeError, e.g. "unknown symbol table entry cache type") is reported,
    never raised."""
    path = tmp_path / "d.hdf5"
    with DatasetWriter(path, ENV_ARGS) as writer:
        for seed in range(12):
            writer.add(_episode(4, seed))
    original = path.read_bytes()
    rng = np.random.default_rng(7)
    for _ in range(60):
        data = bytearray(original)
        data[int(rng.integers(0, len(data)))] ^= int(rng.integers(1, 256))
        mutated = tmp_path / "m.hdf5"
        mutated.write_bytes(bytes(data))
        try:
            validate_dataset(mutated)
        except OlafError:
            pass  # said in one line
