"""Write and read datasets, one episode at a time, so that no finished episode is ever lost.

While a collection runs, each finished episode goes to its own shard file in ``<out>.parts/``
(written to a temporary name, then renamed), and ``<out>`` itself is rewritten (also atomically)
as a small index whose ``data/demo_<i>`` entries are HDF5 external links to the shards. At every
moment ``<out>`` is a complete, readable dataset of the finished episodes, even if the process
is killed. :meth:`DatasetWriter.close` then folds the shards into one self-contained file.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from olaf.data.episode import Episode
from olaf.data.robomimic import robomimic_env_args, write_masks, written_env_args
from olaf.data.schema import (
    DIGEST_ATTR,
    INCOMPLETE_ATTR,
    SCHEMA_ATTR,
    SCHEMA_VERSION,
    STILL_RUNNING,
    episode_index,
    episode_name,
)
from olaf.errors import DatasetError, OlafError
from olaf.files import atomic_write, exclusive_temp


def check_output_path(path: str | Path, overwrite: bool) -> Path:
    """Fail early, with one clear line, if ``path`` cannot be written."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise OlafError(f"{path} already exists; pass --overwrite to replace it")
    if path.is_dir():
        raise OlafError(f"{path} is a directory, not a dataset file")
    writable_parent(path)
    return path


@contextlib.contextmanager
def staged_output(path: Path) -> Iterator[Path]:
    """A fresh temporary file name in ``path``'s folder, to write the whole dataset under; it is
    moved onto ``path`` only when the block finishes, and removed (with its ``.parts/``) if the
    block fails. The name is created exclusively (:func:`olaf.files.exclusive_temp`: never an
    existing file or a planted symlink), so nothing but this block writes there."""
    writable_parent(path)
    tmp = exclusive_temp(path, suffix=".partial")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
        shutil.rmtree(tmp.with_name(tmp.name + ".parts"), ignore_errors=True)


def writable_parent(path: Path) -> Path:
    """``path``'s folder, if it exists and can be written; else one clear error."""
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OlafError(f"cannot write {path}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise OlafError(f"cannot write {path}: directory {parent} is not writable")
    return parent


def _write_episode(group: h5py.Group, episode: Episode, compress: bool) -> None:
    def put(parent: h5py.Group, name: str, data: np.ndarray) -> None:
        image = data.dtype == np.uint8 and data.ndim == 4
        kwargs = {"compression": "gzip", "compression_opts": 4} if (compress and image) else {}
        parent.create_dataset(name, data=data, **kwargs)

    for key in ("obs", "next_obs"):
        sub = group.create_group(key)
        for name, data in getattr(episode, key).items():
            put(sub, name, data)
    for name in ("actions", "rewards", "dones", "states", "action_modes"):
        put(group, name, getattr(episode, name))
    for name, data in episode.extras.items():
        put(group, name, data)
    for name, columns in episode.tables.items():
        table = group.create_group(name)
        for column, data in columns.items():
            data = np.asarray(data)
            if data.dtype.kind in "UO":
                table.create_dataset(column, data=[str(v) for v in data], dtype=h5py.string_dtype())
            else:
                table.create_dataset(column, data=data)
    group.attrs["num_samples"] = len(episode)
    for name, value in episode.attrs.items():
        group.attrs[name] = json.dumps(value) if isinstance(value, (dict, list)) else value
    group.attrs[DIGEST_ATTR] = episode_digest(group)


UNCHECKED_DATASET = "weights"  # olaf.data.sequence.WEIGHTS_KEY: per-step sample weights a user may add


def episode_digest(group: h5py.Group) -> str:
    """sha256 of everything an episode holds as stored (every dataset's path, dtype, shape and
    values, and its attributes), so ``validate`` can tell a corrupted or altered episode. The
    per-step ``weights`` array is left out: it is the one field users set after writing."""
    digest = hashlib.sha256()

    def visit(name: str, item: Any) -> None:
        if isinstance(item, h5py.Dataset) and name != UNCHECKED_DATASET:
            value = item[()]
            digest.update(f"{name}|{item.dtype.str}|{item.shape}|".encode())
            if item.dtype.kind == "O":
                digest.update(b"\x00".join(v if isinstance(v, bytes) else str(v).encode() for v in np.ravel(value)))
            else:
                digest.update(np.ascontiguousarray(value).tobytes())

    group.visititems(visit)
    for key in sorted(group.attrs):
        if key != DIGEST_ATTR:
            digest.update(f"@{key}={group.attrs[key]!r}".encode())
    return digest.hexdigest()


def _write_root_attrs(data: h5py.Group, root: h5py.File, env_args: dict[str, Any], total: int,
                      attrs: dict[str, Any]) -> None:
    """The file's attributes and robomimic's filter keys (:mod:`olaf.data.robomimic`)."""
    root.attrs[SCHEMA_ATTR] = SCHEMA_VERSION
    data.attrs["total"] = int(total)
    data.attrs["env_args"] = json.dumps(written_env_args(env_args))
    for name, value in attrs.items():
        data.attrs[name] = json.dumps(value) if isinstance(value, (dict, list)) else value
    write_masks(root, list(data.keys()))


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold Ctrl-C and SIGTERM until the block is done: an interrupt inside HDF5's C code can
    leave the library unable to write the final file. The signal is delivered right after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: caught.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if caught:
            handler = previous[caught[0]]
            if callable(handler):
                handler(caught[0], None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), caught[0])


class DatasetWriter:
    """Append episodes to a dataset file; safe against interruption at any point."""

    def __init__(self, path: str | Path, env_args: dict[str, Any], overwrite: bool = False,
                 attrs: dict[str, Any] | None = None, compress_images: bool = True) -> None:
        self.path = check_output_path(path, overwrite)
        self.env_args = env_args
        self.attrs = dict(attrs or {})
        self.compress_images = compress_images
        self.parts = self.path.with_name(self.path.name + ".parts")
        if self.parts.exists():
            shutil.rmtree(self.parts)
        self.parts.mkdir()
        self._episodes: list[tuple[str, int]] = []  # (name, num_samples)
        self._closed = False
        self._write_index()

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __len__(self) -> int:
        return len(self._episodes)

    def add(self, episode: Episode) -> str:
        """Store one finished episode durably; returns its name (``demo_<i>``)."""
        if self._closed:
            raise RuntimeError("writer is closed")
        name = episode_name(len(self._episodes))
        with _signals_deferred():
            with atomic_write(self.parts / f"{name}.hdf5") as tmp, h5py.File(tmp, "w") as f:
                _write_episode(f.create_group(name), episode, self.compress_images)
            self._episodes.append((name, len(episode)))
            self._write_index()
        return name

    def _write_index(self) -> None:
        with atomic_write(self.path) as tmp, h5py.File(tmp, "w") as f:
            data = f.create_group("data")
            for name, _ in self._episodes:
                data[name] = h5py.ExternalLink(f"{self.parts.name}/{name}.hdf5", f"/{name}")
            # until close() says otherwise, the index is a partial dataset (a SIGKILL leaves it so)
            _write_root_attrs(data, f, self.env_args, sum(n for _, n in self._episodes),
                              {**self.attrs, INCOMPLETE_ATTR: self.attrs.get(INCOMPLETE_ATTR, STILL_RUNNING)})

    def close(self, incomplete: str | None = None) -> None:
        """Fold the shards into one self-contained file (atomically) and remove them. ``incomplete``
        says why the run stopped early (interrupted, an error); it is kept in the file, so
        ``validate`` and ``train`` can tell a partial dataset from a finished one."""
        if self._closed:
            return
        self._closed = True
        if incomplete:
            self.attrs[INCOMPLETE_ATTR] = incomplete
        with _signals_deferred():
            self._fold()

    def _fold(self) -> None:
        with atomic_write(self.path) as tmp, h5py.File(tmp, "w") as f:
            data = f.create_group("data")
            for name, _ in self._episodes:
                with h5py.File(self.parts / f"{name}.hdf5", "r") as shard:
                    shard.copy(shard[name], data, name=name)
            _write_root_attrs(data, f, self.env_args, sum(n for _, n in self._episodes), self.attrs)
        shutil.rmtree(self.parts, ignore_errors=True)


def open_dataset(path: str | Path) -> h5py.File:
    """Open a dataset for reading, with a clear error for missing or unreadable files."""
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"{path}: no such file")
    if path.is_dir():
        raise DatasetError(f"{path}: is a directory, not a dataset file")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise DatasetError(f"{path}: not a readable HDF5 file (truncated or corrupt?): {exc}") from None


def episode_names(f: h5py.File) -> list[str]:
    if "data" not in f:
        raise DatasetError(f"{f.filename}: missing group 'data'")
    return sorted(f["data"].keys(), key=episode_index)


def env_args_of(f: h5py.File) -> dict[str, Any]:
    """The file's ``env_args``, with robomimic's ``type`` key even where an older file lacks it."""
    try:
        args = json.loads(f["data"].attrs["env_args"])
    except (KeyError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{f.filename}: data.attrs['env_args'] is missing or not JSON") from exc
    if not isinstance(args, dict):
        raise DatasetError(f"{f.filename}: data.attrs['env_args'] is {type(args).__name__}, not a JSON object")
    return robomimic_env_args(args)


def decode_attr(value: Any) -> Any:
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, str) and value[:1] in "[{":
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_episode(group: h5py.Group) -> Episode:
    known = {"obs", "next_obs", "actions", "rewards", "dones", "states", "action_modes"}
    return Episode(
        obs={k: group["obs"][k][()] for k in group["obs"]},
        next_obs={k: group["next_obs"][k][()] for k in group["next_obs"]},
        actions=group["actions"][()],
        rewards=group["rewards"][()],
        dones=group["dones"][()],
        states=group["states"][()],
        action_modes=group["action_modes"][()],
        attrs={k: decode_attr(v) for k, v in group.attrs.items() if k not in ("num_samples", DIGEST_ATTR)},
        extras={k: group[k][()] for k in group if k not in known and isinstance(group[k], h5py.Dataset)},
        tables={k: {c: _read_column(group[k][c]) for c in group[k]}
                for k in group if k not in known and isinstance(group[k], h5py.Group)},
    )


def _read_column(dataset: h5py.Dataset) -> np.ndarray:
    if h5py.check_string_dtype(dataset.dtype) is not None:
        return np.array(dataset.asstr()[()], dtype=object)
    return dataset[()]


def iter_episodes(path: str | Path) -> Iterator[tuple[str, Episode]]:
    with open_dataset(path) as f:
        for name in episode_names(f):
            yield name, read_episode(f["data"][name])


def fold_index(path: str | Path) -> int:
    """Make the index a killed run left behind (episodes as links into ``<path>.parts/``) one
    self-contained file, atomically, and remove the shards; returns the episodes kept: those the
    index links and a finished shard it did not link yet. The file stays marked incomplete (the run
    did not finish)."""
    path = Path(path)
    parts = path.with_name(path.name + ".parts")
    if not parts.is_dir():
        raise DatasetError(f"{path}: no {parts.name}/ beside it: nothing to fold (the file is self-contained)")
    with open_dataset(path) as f:
        data = f["data"]
        names = episode_names(f)
        attrs = {key: decode_attr(value) for key, value in data.attrs.items() if key not in ("total", "env_args")}
        env_args = env_args_of(f)
        total = sum(int(data[name].attrs["num_samples"]) for name in names)
    # a kill between an episode's shard (renamed into place only when complete) and the index that
    # links it leaves that shard unlinked: it is a finished episode, kept
    while (parts / f"{episode_name(len(names))}.hdf5").is_file():
        name = episode_name(len(names))
        try:
            with h5py.File(parts / f"{name}.hdf5", "r") as shard:
                total += int(shard[name].attrs["num_samples"])
        except (OSError, KeyError):
            break  # not a shard this writer finished: left out
        names.append(name)
    if attrs.get(INCOMPLETE_ATTR) == STILL_RUNNING:
        attrs[INCOMPLETE_ATTR] = f"the run writing it stopped without finishing (killed?) after {len(names)} episodes"
    with _signals_deferred(), atomic_write(path) as tmp, h5py.File(tmp, "w") as out:
        group = out.create_group("data")
        for name in names:
            with h5py.File(parts / f"{name}.hdf5", "r") as shard:
                shard.copy(shard[name], group, name=name)
        _write_root_attrs(group, out, env_args, total, attrs)
    shutil.rmtree(parts, ignore_errors=True)
    return len(names)
