"""What robomimic 0.3.0 reads from an olaf file: env metadata with its ``type`` key, and the
``mask/train`` / ``mask/valid`` filter keys its configs select."""

from __future__ import annotations

import importlib.metadata
import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from olaf.data.episode import Episode
from olaf.data.hdf5 import DatasetWriter, env_args_of, open_dataset
from olaf.data.schema import ActionMode
from olaf.data.validate import validate_dataset

# what an olaf task env's env_args() returns (olaf.envs.base): no robomimic "type" key
ENV_ARGS = {"env_name": "PickPlaceCan", "env_type": 1, "env_kwargs": {"horizon": 300},
            "olaf": {"task": "can", "config": {"task": "can"}}}


def _episode(n: int, seed: int) -> Episode:
    rng = np.random.default_rng(seed)
    obs = {"object": rng.normal(size=(n, 4))}
    return Episode(obs=obs, next_obs={k: v + 1 for k, v in obs.items()}, actions=rng.uniform(-1, 1, size=(n, 7)),
                   rewards=np.zeros(n), dones=np.r_[np.zeros(n - 1), 1], states=rng.normal(size=(n, 5)),
                   action_modes=np.full(n, int(ActionMode.DEMO), dtype=np.int8))


def _dataset(path: Path, count: int) -> Path:
    with DatasetWriter(path, ENV_ARGS) as writer:
        for i in range(count):
            writer.add(_episode(3, i))
    return path


def _robomimics_split(names: list[str]) -> tuple[list[str], list[str]]:
    """robomimic 0.3.0's scripts/split_train_val.py with its defaults (--ratio 0.1, np.random.seed(0))."""
    demos = sorted(names)
    num_val = int(0.1 * len(demos))
    mask = np.zeros(len(demos))
    mask[:num_val] = 1.0
    np.random.RandomState(0).shuffle(mask)
    mask = mask.astype(int)
    return [demos[i] for i in (1 - mask).nonzero()[0]], [demos[i] for i in mask.nonzero()[0]]


def test_env_args_carry_the_type_key_robomimic_reads(tmp_path: Path) -> None:
    path = _dataset(tmp_path / "d.hdf5", 2)
    with h5py.File(path) as f:
        env_meta = json.loads(f["data"].attrs["env_args"])  # robomimic's FileUtils.get_env_metadata_from_dataset
    # robomimic's EnvUtils.get_env_type and create_env_from_metadata read these three
    assert env_meta["type"] == 1  # EB.EnvType.ROBOSUITE_TYPE
    assert env_meta["env_name"] == "PickPlaceCan" and env_meta["env_kwargs"] == {"horizon": 300}
    assert env_meta["env_type"] == 1 and env_meta["olaf"]["task"] == "can"  # what olaf reads beside them
    # robomimic's check_env_version compares this with its robosuite's
    assert env_meta["env_version"] == importlib.metadata.version("robosuite")


def test_an_old_file_with_only_env_type_still_reads_and_validates(tmp_path: Path) -> None:
    path = _dataset(tmp_path / "d.hdf5", 2)
    with h5py.File(path, "r+") as f:  # as olaf wrote files before 2026-12-18
        f["data"].attrs["env_args"] = json.dumps(ENV_ARGS)
        del f["mask"]
    with open_dataset(path) as f:
        assert env_args_of(f)["type"] == 1
    assert validate_dataset(path).ok


def test_files_have_robomimics_train_and_valid_filter_keys(tmp_path: Path) -> None:
    path = _dataset(tmp_path / "d.hdf5", 23)
    with h5py.File(path) as f:
        names = list(f["data"])
        train, valid = f["mask/train"], f["mask/valid"]
        assert train.dtype.kind == "S" and valid.dtype.kind == "S"  # byte strings, as robomimic writes them
        # robomimic's SequenceDataset(filter_by_attribute=...) reads them like this
        got_train = [e.decode("utf-8") for e in np.array(train[:])]
        got_valid = [e.decode("utf-8") for e in np.array(valid[:])]
    assert len(got_valid) == 2 and len(got_train) == 21
    assert sorted(got_train + got_valid) == sorted(names)
    assert (got_train, got_valid) == _robomimics_split(names)  # deterministic: robomimic's own split
    again = _dataset(tmp_path / "e.hdf5", 23)
    with h5py.File(again) as f:
        assert [e.decode() for e in f["mask/valid"][:]] == got_valid


def test_a_small_file_keeps_every_episode_in_train(tmp_path: Path) -> None:
    path = _dataset(tmp_path / "d.hdf5", 4)
    with h5py.File(path) as f:
        assert sorted(e.decode() for e in f["mask/train"][:]) == ["demo_0", "demo_1", "demo_2", "demo_3"]
        assert f["mask/valid"].shape == (0,)


@pytest.mark.parametrize("damage", ["unknown name", "in both", "one left out", "not bytes"])
def test_validate_checks_the_filter_keys(tmp_path: Path, damage: str) -> None:
    path = _dataset(tmp_path / "d.hdf5", 12)
    with h5py.File(path, "r+") as f:
        train = [e.decode() for e in f["mask/train"][:]]
        valid = [e.decode() for e in f["mask/valid"][:]]
        del f["mask/train"]
        if damage == "unknown name":
            train = train + ["demo_99"]
        elif damage == "in both":
            train = train + valid[:1]
        elif damage == "one left out":
            train = train[1:]
        if damage == "not bytes":
            f["mask/train"] = np.arange(len(train))
        else:
            f["mask/train"] = np.array(train, dtype="S")
    report = validate_dataset(path)
    assert not report.ok
    expected = {"unknown name": "demo_99", "in both": "both mask/train and mask/valid",
                "one left out": "in no mask", "not bytes": "byte strings"}[damage]
    assert any(expected in problem for problem in report.problems), report.problems
