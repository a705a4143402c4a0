"""olaf datasets as LeRobotDataset v3.0 folders, and back.

The layout is the one lerobot's ``LeRobotDataset.create`` + ``add_frame`` + ``save_episode`` +
``finalize`` write (lerobot 0.4.4, ``CODEBASE_VERSION = "v3.0"``)::

    meta/info.json                      codebase_version, fps, features, totals, path templates
    meta/stats.json                     per feature: min, max, mean, std, count, q01 q10 q50 q90 q99
    meta/tasks.parquet                  task text (the index) -> task_index
    meta/episodes/chunk-000/file-000.parquet   one row per episode: length, from/to indices,
                                        data and video file indices, video timestamps, stats/...
    data/chunk-000/file-000.parquet     one row per frame
    videos/<key>/chunk-000/file-000.mp4 each camera, episodes one after another (AV1, yuv420p)

The mapping: low-dim observations -> ``observation.state`` (float32, named ``key[i]``), each
camera -> ``observation.images.<camera>``, ``actions`` -> ``action`` (float32), rewards and dones
-> ``next.reward`` / ``next.done``; olaf's per-step labels -> ``action_mode`` and ``intv_label``
(int: -1 demo, 0 robot, 1 intervention, -10 pre-intervention) and lerobot's bool ``intervention``;
a relabeled dataset's ``relabel_status``, ``relabel_candidate`` and ``relabel_original_actions``
(so a relabel can be undone); the simulator state -> ``sim_state`` (float64, exact: relabeling
restores it). Each stop's correction (text, kind, step, timestamp, ...) and every other per-episode
table -> ``meta/olaf_<table>.parquet`` (one row per stop, with ``episode_index``); episode
attributes, the final ``next_obs`` and the dataset's ``env_args`` -> ``olaf/...`` columns and the
``olaf`` entry of info.json, which lerobot ignores. lerobot 0.4.4 has no language columns, so the
corrections are not written as ``language_events`` (a newer reader's schema could not be checked
here).

Statistics are lerobot's: per episode exact (numpy; quantiles by linear interpolation), per dataset
the count-weighted combination lerobot's ``aggregate_stats`` computes (exact min, max, mean and
std; quantiles the count-weighted mean of the episodes'). Images: per channel, over the frames,
scaled to [0, 1], shape (3, 1, 1).

Export streams: one episode in memory at a time (data and episode rows are appended to Parquet
writers; video encoders stay open across episodes). Everything is written into a temporary folder
beside OUT and renamed at the end, so OUT is either complete or absent.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from olaf.data.episode import Episode
from olaf.data.hdf5 import (
    DatasetWriter,
    check_output_path,
    env_args_of,
    episode_names,
    open_dataset,
    read_episode,
    writable_parent,
)
from olaf.data.interactions import INTV_LABELS_KEY, IntvLabel
from olaf.data.schema import ACTION_DIM, ActionMode
from olaf.errors import DatasetError, OlafError

CODEBASE_VERSION = "v3.0"
DEFAULT_FPS = 20  # robosuite's control rate in our tasks
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
CHUNKS_SIZE = 1000  # files per chunk folder (lerobot's default)
DATA_FILE_MB = 100  # lerobot's defaults for when a new file is started
VIDEO_FILE_MB = 200
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_CODEC, PIX_FMT, GOP, CRF = "libsvtav1", "yuv420p", 2, 30  # lerobot's encoder settings
ACTION_NAMES = ["dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"]
RELABEL_KEYS = ("relabel_status", "relabel_candidate", "relabel_original_actions")
# lerobot's per-frame "a person acted" flags: lerobot-rollout's DAgger, and HIL-SERL's
INTERVENTION_COLUMNS = ("intervention", "complementary_info.is_intervention")
INSTALL_HINT = "LeRobot export and import need pyarrow (and PyAV for videos): pip install 'olaf[lerobot]'"


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise OlafError(INSTALL_HINT) from None
    return pa, pq


def _av():
    try:
        import av
    except ImportError:
        raise OlafError(INSTALL_HINT + " (or pass --no-videos)") from None
    return av


@contextmanager
def _scheduling_kept() -> Iterator[None]:
    """Give the calling thread back its scheduling policy after the AV1 encoder ran on it.

    SVT-AV1 (``libsvtav1``, lerobot's encoder) moves the thread that drives it to SCHED_FIFO
    priority 99 when it runs as root (measured with PyAV 15's SVT-AV1 4.3.0). Every thread and
    process started from that thread afterwards inherits it, and a busy one (a browser, a render
    thread) then starves the whole machine: a page test hung CI that way after an export.
    """
    if not hasattr(os, "sched_getscheduler"):  # not Linux
        yield
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        yield
    finally:
        if (os.sched_getscheduler(0), os.sched_getparam(0)) != (policy, param):
            os.sched_setscheduler(0, policy, param)


def camera_name(obs_key: str) -> str:
    return obs_key.removesuffix("_image")


# ----- statistics -----

def feature_stats(array: np.ndarray, image: bool = False) -> dict[str, np.ndarray]:
    """lerobot's per-episode statistics of one feature: ``array`` is (T, D) or, for images,
    (T, H, W, C) uint8 (then per channel in [0, 1], shaped (C, 1, 1))."""
    if image:
        flat = array.reshape(-1, array.shape[-1]).astype(np.float64) / 255.0
    else:
        flat = array.reshape(array.shape[0], -1).astype(np.float64)
    stats = {"min": flat.min(0), "max": flat.max(0), "mean": flat.mean(0), "std": flat.std(0)}
    for q in QUANTILES:
        stats[f"q{int(q * 100):02d}"] = np.quantile(flat, q, axis=0)
    if image:
        stats = {k: v.reshape(-1, 1, 1) for k, v in stats.items()}
    stats["count"] = np.array([array.shape[0]])
    return stats


class RunningStats:
    """The dataset's statistics from its episodes', as lerobot's ``aggregate_stats`` combines them,
    in constant memory: exact min / max / mean / std, count-weighted quantiles."""

    def __init__(self) -> None:
        self.count = 0
        self.parts: dict[str, np.ndarray] = {}

    def add(self, stats: dict[str, np.ndarray]) -> None:
        n = int(stats["count"][0])
        mean, var = stats["mean"], stats["std"] ** 2
        if not self.count:
            self.parts = {"min": stats["min"].copy(), "max": stats["max"].copy(), "mean": mean.copy(),
                          "m2": var * n, **{k: v * n for k, v in stats.items() if k.startswith("q")}}
        else:
            total = self.count + n
            delta = mean - self.parts["mean"]
            self.parts["m2"] = self.parts["m2"] + var * n + delta ** 2 * self.count * n / total
            self.parts["mean"] = self.parts["mean"] + delta * n / total
            self.parts["min"] = np.minimum(self.parts["min"], stats["min"])
            self.parts["max"] = np.maximum(self.parts["max"], stats["max"])
            for k in stats:
                if k.startswith("q"):
                    self.parts[k] = self.parts[k] + stats[k] * n
        self.count += n

    def result(self) -> dict[str, np.ndarray]:
        out = {"min": self.parts["min"], "max": self.parts["max"], "mean": self.parts["mean"],
               "std": np.sqrt(self.parts["m2"] / self.count), "count": np.array([self.count])}
        out.update({k: v / self.count for k, v in self.parts.items() if k.startswith("q")})
        return out


def _listed(stats: dict[str, np.ndarray]) -> dict[str, Any]:
    return {k: v.tolist() for k, v in stats.items()}


# ----- export -----

@dataclass
class ExportReport:
    out: Path
    episodes: int
    frames: int
    cameras: list[str]
    videos: bool
    seconds: float


@dataclass
class _Layout:
    """What one olaf dataset's episodes look like (from the first episode; all must match)."""

    state_keys: list[tuple[str, int]]
    image_keys: list[tuple[str, tuple[int, ...]]]
    state_dim: int
    relabel: list[str]
    has_labels: bool
    tables: dict[str, dict[str, dict[str, Any]]]

    @classmethod
    def of(cls, episode: Episode) -> _Layout:
        state, images = [], []
        for key in sorted(episode.obs):
            value = episode.obs[key]
            if value.dtype == np.uint8 and value.ndim == 4:
                images.append((key, tuple(value.shape[1:])))
            elif value.ndim == 2:
                state.append((key, int(value.shape[1])))
            else:
                raise DatasetError(f"observation {key!r} has shape {value.shape}: neither (T, D) nor "
                                   "(T, H, W, C) uint8")
        tables = {name: {col: {"dtype": str(values.dtype), "shape": list(values.shape[1:])}
                         for col, values in columns.items()} for name, columns in sorted(episode.tables.items())}
        return cls(state, images, sum(d for _, d in state), [k for k in RELABEL_KEYS if k in episode.extras],
                   INTV_LABELS_KEY in episode.extras, tables)

    def check(self, name: str, episode: Episode) -> None:
        other = _Layout.of(episode)
        if (other.state_keys, other.image_keys, other.relabel, other.has_labels) != (
                self.state_keys, self.image_keys, self.relabel, self.has_labels):
            raise DatasetError(f"{name}: its observations or labels differ from the first episode's; a LeRobot "
                               "dataset has one feature set")

    def features(self, videos: bool) -> dict[str, dict[str, Any]]:
        names = [f"{key}[{i}]" for key, dim in self.state_keys for i in range(dim)]
        features: dict[str, dict[str, Any]] = {
            "observation.state": {"dtype": "float32", "shape": [self.state_dim], "names": names}}
        for key, shape in self.image_keys:
            features[f"observation.images.{camera_name(key)}"] = {
                "dtype": "video" if videos else "image", "shape": list(shape),
                "names": ["height", "width", "channels"]}
        features["action"] = {"dtype": "float32", "shape": [ACTION_DIM], "names": ACTION_NAMES}
        features["next.reward"] = {"dtype": "float32", "shape": [1], "names": None}
        features["next.done"] = {"dtype": "bool", "shape": [1], "names": None}
        features["action_mode"] = {"dtype": "int64", "shape": [1], "names": None}
        features["intv_label"] = {"dtype": "int64", "shape": [1], "names": None}
        features["intervention"] = {"dtype": "bool", "shape": [1], "names": None}
        if "relabel_status" in self.relabel:
            features["relabel_status"] = {"dtype": "int64", "shape": [1], "names": None}
        if "relabel_candidate" in self.relabel:
            features["relabel_candidate"] = {"dtype": "int64", "shape": [1], "names": None}
        if "relabel_original_actions" in self.relabel:
            features["relabel_original_actions"] = {"dtype": "float32", "shape": [ACTION_DIM],
                                                    "names": ACTION_NAMES}
        features["sim_state"] = {"dtype": "float64", "shape": [None], "names": None}  # filled in below
        for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
            features[key] = {"dtype": "float32" if key == "timestamp" else "int64", "shape": [1], "names": None}
        return features


def _intv_labels(episode: Episode) -> np.ndarray:
    if INTV_LABELS_KEY in episode.extras:
        return np.asarray(episode.extras[INTV_LABELS_KEY], dtype=np.int64)
    return np.asarray(episode.action_modes, dtype=np.int64)  # demos: -1; robot 0; intervention 1


def _png(image: np.ndarray) -> bytes:
    import io

    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    return buffer.getvalue()


def _arrow_type(pa, feature: dict[str, Any]):
    scalar = {"float32": pa.float32(), "float64": pa.float64(), "int64": pa.int64(), "bool": pa.bool_()}
    if feature["dtype"] == "image":
        return pa.struct([("bytes", pa.binary()), ("path", pa.string())])
    if feature["shape"] == [1]:
        return scalar[feature["dtype"]]
    return pa.list_(scalar[feature["dtype"]], feature["shape"][0])


class _Video:
    """One camera's MP4 files: an open encoder that frames are appended to, episode after episode."""

    def __init__(self, root: Path, key: str, fps: int, shape: tuple[int, ...]) -> None:
        self.root, self.key, self.fps, self.shape = root, key, fps, shape
        self.chunk = self.file = 0
        self.container = None
        self.frames = 0  # in the current file

    def _open(self) -> None:
        av = _av()
        path = self.root / VIDEO_PATH.format(video_key=self.key, chunk_index=self.chunk, file_index=self.file)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.container = av.open(str(path), "w")
        self.stream = self.container.add_stream(VIDEO_CODEC, rate=self.fps, options={"g": str(GOP), "crf": str(CRF)})
        self.stream.pix_fmt = PIX_FMT
        self.stream.height, self.stream.width = self.shape[0], self.shape[1]
        self.frames = self.bytes = 0

    def add_episode(self, frames: np.ndarray) -> dict[str, Any]:
        av = _av()
        if self.container is not None and self.bytes / 2 ** 20 >= VIDEO_FILE_MB:
            self.close()
            self.chunk, self.file = (self.chunk + 1, 0) if self.file == CHUNKS_SIZE - 1 else (self.chunk, self.file + 1)
        if self.container is None:
            self._open()
        start = self.frames
        with _scheduling_kept():
            for image in frames:
                frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
                frame.pts = self.frames
                for packet in self.stream.encode(frame):
                    self.bytes += packet.size
                    self.container.mux(packet)
                self.frames += 1
        prefix = f"videos/{self.key}"
        return {f"{prefix}/chunk_index": self.chunk, f"{prefix}/file_index": self.file,
                f"{prefix}/from_timestamp": start / self.fps, f"{prefix}/to_timestamp": self.frames / self.fps}

    def close(self) -> None:
        if self.container is not None:
            with _scheduling_kept():
                for packet in self.stream.encode():
                    self.container.mux(packet)
                self.container.close()
            self.container = None

    def info(self) -> dict[str, Any]:
        av = _av()
        with av.open(str(self.root / VIDEO_PATH.format(video_key=self.key, chunk_index=0, file_index=0))) as f:
            stream = f.streams.video[0]
            return {"video.height": stream.height, "video.width": stream.width,
                    "video.codec": stream.codec_context.codec.canonical_name, "video.pix_fmt": stream.pix_fmt,
                    "video.is_depth_map": False, "video.fps": int(stream.base_rate), "video.channels": 3,
                    "has_audio": False}


class _ParquetFiles:
    """Rows appended to ``chunk-NNN/file-MMM.parquet`` files under ``template``, a new file once the
    current one holds ``max_mb``. Rows are buffered into row groups of about ``group_rows`` rows, so
    the writer's per-row-group metadata stays small and is bounded by the file size."""

    def __init__(self, root: Path, template: str, schema, max_mb: float, group_rows: int = 4096) -> None:
        self.root, self.template, self.schema, self.max_mb = root, template, schema, max_mb
        self.group_rows = group_rows
        self.chunk = self.file = 0
        self.writer = None
        self.bytes = 0  # in the current file, buffered rows included
        self.buffer: list = []

    def write(self, table) -> tuple[int, int]:
        """Queue ``table``; returns the (chunk, file) it will be in."""
        if self.bytes and self.bytes / 2 ** 20 >= self.max_mb:
            self._flush()
            self._close_file()
            self.chunk, self.file = (self.chunk + 1, 0) if self.file == CHUNKS_SIZE - 1 else (self.chunk, self.file + 1)
            self.bytes = 0
        self.buffer.append(table)
        self.bytes += table.nbytes
        if sum(t.num_rows for t in self.buffer) >= self.group_rows:
            self._flush()
        return self.chunk, self.file

    def _flush(self) -> None:
        if not self.buffer:
            return
        pa, pq = _pyarrow()
        if self.writer is None:
            path = self.root / self.template.format(chunk_index=self.chunk, file_index=self.file)
            path.parent.mkdir(parents=True, exist_ok=True)
            self.writer = pq.ParquetWriter(path, self.schema, compression="snappy")
        self.writer.write_table(pa.concat_tables(self.buffer), row_group_size=10 ** 9)
        self.buffer = []

    def _close_file(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None

    def close(self) -> None:
        self._flush()
        self._close_file()


def _table_rows(name: str, columns: dict[str, np.ndarray], episode_index: int, fps: int) -> list[dict[str, Any]]:
    n = len(next(iter(columns.values()))) if columns else 0
    rows = []
    for i in range(n):
        row: dict[str, Any] = {"episode_index": episode_index}
        for col, values in columns.items():
            value = values[i]
            row[col] = value.tolist() if isinstance(value, np.ndarray) else (
                value.item() if isinstance(value, np.generic) else value)
        if "step" in columns:
            row["frame_index"] = int(columns["step"][i])
            row["timestamp"] = float(columns["step"][i]) / fps
        rows.append(row)
    return rows


def _output_folder(out: Path, overwrite: bool) -> Path:
    if out.exists() and not overwrite:
        raise OlafError(f"{out} already exists; pass --overwrite to replace it")
    if out.exists() and not out.is_dir():
        raise OlafError(f"{out} exists and is not a folder")
    return writable_parent(out) / f".{out.name}.partial-{os.getpid()}"


def _replace_folder(tmp: Path, out: Path) -> None:
    if out.exists():
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        out.rename(old)
        tmp.rename(out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(out)


def export_lerobot(path: str | Path, out: str | Path, task_text: str, fps: int = DEFAULT_FPS, videos: bool = True,
                   overwrite: bool = False, robot_type: str = "panda",
                   progress: Callable[[int, int], None] | None = None) -> ExportReport:
    """Write the olaf dataset ``path`` as a LeRobotDataset v3.0 folder ``out``."""
    pa, pq = _pyarrow()
    if fps <= 0:
        raise OlafError(f"--fps must be positive, got {fps}")
    out = Path(out)
    tmp = _output_folder(out, overwrite)
    start = time.perf_counter()
    with open_dataset(path) as f:
        names = episode_names(f)
        if not names:
            raise DatasetError(f"{path}: has no episodes to export")
        env_args = env_args_of(f)
        data_attrs = {k: _jsonable(v) for k, v in f["data"].attrs.items() if k not in ("env_args", "total")}
        first = read_episode(f["data"][names[0]])
        layout = _Layout.of(first)
        if videos and layout.image_keys:
            _av()
        features = layout.features(videos)
        features["sim_state"]["shape"] = [int(first.states.shape[1])]
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        (tmp / "meta").mkdir()
        try:
            report = _write(f, names, first, layout, features, tmp, task_text, fps, videos, robot_type,
                            {"env_args": env_args, "data_attrs": data_attrs, "source": str(path)}, progress, pa, pq)
            _replace_folder(tmp, out)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    report.out = out
    report.seconds = time.perf_counter() - start
    return report


def _jsonable(value: Any) -> Any:
    from olaf.data.hdf5 import decode_attr

    value = decode_attr(value)
    return value if isinstance(value, (dict, list, str, int, float, bool)) or value is None else str(value)


def _write(f, names, first, layout, features, root, task_text, fps, videos, robot_type, olaf_meta, progress,
           pa, pq) -> ExportReport:
    frame_features = {k: v for k, v in features.items() if v["dtype"] != "video"}
    schema = pa.schema([(k, _arrow_type(pa, v)) for k, v in frame_features.items()])
    data_files = _ParquetFiles(root, DATA_PATH, schema, DATA_FILE_MB)
    cams = [(key, f"observation.images.{camera_name(key)}", shape) for key, shape in layout.image_keys]
    encoders = {feat: _Video(root, feat, fps, shape) for _, feat, shape in cams} if videos else {}
    dataset_stats = {k: RunningStats() for k in features}  # lerobot keeps stats of the index columns too
    episode_rows: list[dict[str, Any]] = []
    episode_files = None
    tables: dict[str, list[dict[str, Any]]] = {name: [] for name in layout.tables}
    table_files: dict[str, Any] = {}
    frames = 0
    try:
        for i, name in enumerate(names):
            episode = first if i == 0 else read_episode(f["data"][name])
            if i:
                layout.check(name, episode)
            if episode.states.shape[1] != features["sim_state"]["shape"][0]:
                raise DatasetError(f"{name}: simulator states have {episode.states.shape[1]} values, the first "
                                   f"episode's {features['sim_state']['shape'][0]}")
            n = len(episode)
            for key, _ in layout.state_keys:  # LeRobot stores no next observations: they must be the next step's
                if not np.array_equal(episode.next_obs[key][:-1], episode.obs[key][1:]):
                    raise DatasetError(f"{name}: next_obs[{key!r}] is not the next step's obs, which a LeRobot "
                                       "dataset cannot hold")
            columns = _frame_columns(episode, layout, cams, videos, fps, i, frames)
            chunk, file = data_files.write(pa.table({k: pa.array(columns[k], type=schema.field(k).type)
                                                     for k in frame_features}, schema=schema))
            row: dict[str, Any] = {"episode_index": i, "tasks": [task_text], "length": n,
                                   "data/chunk_index": chunk, "data/file_index": file,
                                   "dataset_from_index": frames, "dataset_to_index": frames + n}
            for _, feat, _ in cams:
                if videos:
                    row.update(encoders[feat].add_episode(columns["_images"][feat]))
            stats = {}
            for key in dataset_stats:
                if key in columns["_images"]:
                    stats[key] = feature_stats(columns["_images"][key], image=True)
                else:
                    stats[key] = feature_stats(np.asarray(columns["_stats"][key]))
                dataset_stats[key].add(stats[key])
            for key, values in stats.items():
                for stat, value in values.items():
                    row[f"stats/{key}/{stat}"] = value.tolist()
            row["meta/episodes/chunk_index"] = 0
            row["meta/episodes/file_index"] = 0
            row["olaf/name"] = name
            row["olaf/attrs"] = json.dumps({k: _jsonable(v) for k, v in episode.attrs.items()})
            row["olaf/last_next_state"] = np.concatenate(
                [episode.next_obs[k][-1] for k, _ in layout.state_keys]).astype(np.float64).tolist()
            episode_rows.append(row)
            if len(episode_rows) >= 64:
                episode_files = _flush_rows(episode_rows, episode_files, root, pa)
            for table in layout.tables:
                tables[table] += _table_rows(table, episode.tables.get(table, {}), i, fps)
                if len(tables[table]) >= 256:
                    table_files[table] = _flush_table(table, tables[table], table_files.get(table), root, pa, pq)
            frames += n
            if progress:
                progress(i + 1, len(names))
        episode_files = _flush_rows(episode_rows, episode_files, root, pa)
        for table in layout.tables:
            table_files[table] = _flush_table(table, tables[table], table_files.get(table), root, pa, pq)
    finally:
        data_files.close()
        if episode_files is not None:
            episode_files.close()
        for writer in table_files.values():
            if writer is not None:
                writer.close()
        for encoder in encoders.values():
            encoder.close()
    for table, writer in table_files.items():
        if writer is None:  # no rows anywhere: an empty file with the columns' names
            pq.write_table(pa.table({"episode_index": pa.array([], pa.int64())}), root / f"meta/olaf_{table}.parquet")
    for feat, encoder in encoders.items():
        features[feat]["info"] = encoder.info()
    import pandas as pd

    pd.DataFrame({"task_index": [0]}, index=pd.Index([task_text], name=None)).to_parquet(root / "meta/tasks.parquet")
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": robot_type, "total_episodes": len(names),
            "total_frames": frames, "total_tasks": 1, "chunks_size": CHUNKS_SIZE,
            "data_files_size_in_mb": DATA_FILE_MB, "video_files_size_in_mb": VIDEO_FILE_MB, "fps": fps,
            "splits": {"train": f"0:{len(names)}"}, "data_path": DATA_PATH,
            "video_path": VIDEO_PATH if encoders else None, "features": features,
            "olaf": {"state_keys": layout.state_keys, "has_labels": layout.has_labels,
                     "image_keys": [[k, list(s)] for k, s in layout.image_keys],
                     "tables": layout.tables, **olaf_meta}}
    (root / "meta/info.json").write_text(json.dumps(info, indent=4))
    (root / "meta/stats.json").write_text(json.dumps({k: _listed(s.result()) for k, s in dataset_stats.items()},
                                                     indent=4))
    return ExportReport(root, len(names), frames, [c for _, c, _ in cams], bool(encoders), 0.0)


def _frame_columns(episode: Episode, layout: _Layout, cams, videos: bool, fps: int, episode_index: int,
                   offset: int) -> dict[str, Any]:
    n = len(episode)
    state = np.concatenate([episode.obs[k] for k, _ in layout.state_keys], axis=1).astype(np.float32)
    labels = _intv_labels(episode)
    dones = np.asarray(episode.dones).astype(bool)
    cols: dict[str, Any] = {
        "observation.state": list(state), "action": list(np.asarray(episode.actions, dtype=np.float32)),
        "next.reward": np.asarray(episode.rewards, dtype=np.float32), "next.done": dones,
        "action_mode": np.asarray(episode.action_modes, dtype=np.int64), "intv_label": labels,
        "intervention": np.asarray(episode.action_modes) == int(ActionMode.INTERVENTION),
        "sim_state": list(np.asarray(episode.states, dtype=np.float64)),
        "timestamp": (np.arange(n) / fps).astype(np.float32), "frame_index": np.arange(n, dtype=np.int64),
        "episode_index": np.full(n, episode_index, dtype=np.int64),
        "index": np.arange(offset, offset + n, dtype=np.int64), "task_index": np.zeros(n, dtype=np.int64),
    }
    for key in layout.relabel:
        value = np.asarray(episode.extras[key])
        cols[key] = list(value.astype(np.float32)) if value.ndim == 2 else value.astype(np.int64)
    cols["_images"] = {feat: episode.obs[key] for key, feat, _ in cams}
    if not videos:
        for key, feat, _ in cams:
            cols[feat] = [{"bytes": _png(image), "path": None} for image in episode.obs[key]]
    cols["_stats"] = {k: (np.stack(v) if isinstance(v, list) else np.asarray(v).reshape(n, -1))
                      for k, v in cols.items() if not k.startswith("_") and k not in cols["_images"]}
    return cols


def _flush_rows(rows: list[dict[str, Any]], files, root: Path, pa):
    if not rows:
        return files
    table = pa.Table.from_pylist(rows)
    if files is None:
        files = _ParquetFiles(root, EPISODES_PATH, table.schema, DATA_FILE_MB, group_rows=64)
    else:
        table = table.cast(files.schema)
    files.write(table)
    rows.clear()
    return files


def _flush_table(name: str, rows: list[dict[str, Any]], writer, root: Path, pa, pq):
    if not rows:
        return writer
    table = pa.Table.from_pylist(rows)
    if writer is None:
        writer = pq.ParquetWriter(root / f"meta/olaf_{name}.parquet", table.schema)
    else:
        table = table.cast(writer.schema)
    writer.write_table(table)
    rows.clear()
    return writer


# ----- import -----

@dataclass
class ImportReport:
    out: Path
    episodes: int
    frames: int
    skipped: list[str]
    seconds: float


def read_info(folder: str | Path) -> dict[str, Any]:
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetError(f"{folder}: not a folder (a LeRobotDataset is a folder with meta/info.json)")
    path = folder / "meta" / "info.json"
    if not path.exists():
        raise DatasetError(f"{folder}: no meta/info.json, not a LeRobotDataset folder")
    try:
        info = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: not JSON ({exc})") from None
    version = info.get("codebase_version")
    if version != CODEBASE_VERSION:
        raise DatasetError(f"{folder}: LeRobotDataset {version!r}; olaf reads {CODEBASE_VERSION} (convert it with "
                           "lerobot's convert_dataset_v21_to_v30 first)")
    if not isinstance(info.get("features"), dict):
        raise DatasetError(f"{path}: has no 'features' table")
    return info


def _state_layout(info: dict[str, Any]) -> list[tuple[str, int]]:
    olaf = info.get("olaf") or {}
    if olaf.get("state_keys"):
        return [(k, int(d)) for k, d in olaf["state_keys"]]
    feature = info["features"]["observation.state"]
    return [("state", int(feature["shape"][0]))]


def import_lerobot(folder: str | Path, out: str | Path, overwrite: bool = False,
                   progress: Callable[[int, int], None] | None = None) -> ImportReport:
    """Read a LeRobotDataset v3.0 folder with low-dim state into an olaf dataset (HDF5). Refused:
    another format version, no ``observation.state``, an ``action`` that is not 7 floats (olaf's
    [dx dy dz droll dpitch dyaw gripper] end-effector deltas). Cameras are not imported (their
    features are named in the report). Data recorded outside olaf has no simulator states, so it
    can be trained on but not relabeled (relabeling restores the simulator at each stop)."""
    _, pq = _pyarrow()
    start = time.perf_counter()
    folder = Path(folder)
    info = read_info(folder)
    features = info["features"]
    if "observation.state" not in features:
        raise DatasetError(f"{folder}: no 'observation.state' feature; olaf imports low-dim state only "
                           f"(features: {', '.join(sorted(features))})")
    action = features.get("action")
    if action is None or list(action.get("shape", [])) != [ACTION_DIM] or action.get("dtype") not in (
            "float32", "float64"):
        raise DatasetError(f"{folder}: 'action' is {action and (action.get('dtype'), action.get('shape'))}; olaf's "
                           f"action is {ACTION_DIM} floats (dx dy dz droll dpitch dyaw gripper, end-effector deltas), "
                           "so this dataset's actions cannot be trained or relabeled as olaf's")
    check_output_path(out, overwrite)
    olaf = info.get("olaf") or {}
    env_args = olaf.get("env_args") or {"env_name": f"lerobot:{info.get('robot_type') or 'unknown'}", "env_type": 0,
                                        "env_kwargs": {}}
    skipped = sorted(k for k, v in features.items() if v.get("dtype") in ("video", "image"))
    state_keys = _state_layout(info)
    tables = {name: _read_table(folder, name, cols) for name, cols in (olaf.get("tables") or {}).items()}
    meta_rows = _episode_meta(folder, pq)
    data_attrs = olaf.get("data_attrs") or {}
    count = frames = 0
    total = int(info.get("total_episodes", len(meta_rows)))
    with DatasetWriter(out, env_args, overwrite=overwrite,
                       attrs={k: v for k, v in data_attrs.items() if k != "olaf_incomplete"}) as writer:
        for index, columns in _episodes_of(folder, pq):
            meta = meta_rows.get(index, {})
            writer.add(_episode(columns, state_keys, meta, {t: rows.get(index, {}) for t, rows in tables.items()},
                                olaf.get("tables") or {}, index, olaf.get("has_labels") if olaf else None))
            count += 1
            frames += len(columns["action"])
            if progress:
                progress(count, total)
    return ImportReport(Path(out), count, frames, skipped, time.perf_counter() - start)


def _episode_meta(folder: Path, pq) -> dict[int, dict[str, Any]]:
    rows = {}
    files = sorted((folder / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        raise DatasetError(f"{folder}: no meta/episodes/chunk-*/file-*.parquet, not a LeRobotDataset v3.0 folder")
    wanted = ("episode_index", "length", "olaf/attrs", "olaf/last_next_state", "olaf/name")
    for path in files:
        table = pq.read_table(path, columns=[c for c in wanted if c in pq.read_schema(path).names])
        for row in table.to_pylist():
            rows[int(row["episode_index"])] = row
    return rows


def _episodes_of(folder: Path, pq) -> Iterator[tuple[int, dict[str, list]]]:
    """Each episode's frame columns, streaming the data files in order (episodes are contiguous)."""
    files = sorted((folder / "data").glob("chunk-*/file-*.parquet"))
    if not files:
        raise DatasetError(f"{folder}: no data/chunk-*/file-*.parquet")
    current, columns = None, None
    for path in files:
        parquet = pq.ParquetFile(path)
        names = [n for n in parquet.schema_arrow.names if not n.startswith("observation.images.")]
        for batch in parquet.iter_batches(columns=names, batch_size=4096):
            data = batch.to_pydict()
            episodes = np.asarray(data["episode_index"])
            cuts = np.flatnonzero(np.diff(episodes)) + 1
            for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, len(episodes)]):
                index = int(episodes[lo])
                if index != current:
                    if columns is not None:
                        yield current, columns
                    current, columns = index, {k: [] for k in data}
                for k in data:
                    columns[k].extend(data[k][lo:hi])
    if columns is not None:
        yield current, columns


def _read_table(folder: Path, name: str, spec: dict[str, dict[str, Any]]) -> dict[int, dict[str, np.ndarray]]:
    _, pq = _pyarrow()
    path = folder / "meta" / f"olaf_{name}.parquet"
    out: dict[int, dict[str, np.ndarray]] = {}
    if not path.exists():
        return out
    rows = pq.read_table(path).to_pylist()
    grouped: dict[int, list[dict[str, Any]]] = {}
    for row in rows:
        grouped.setdefault(int(row["episode_index"]), []).append(row)
    for index, group in grouped.items():
        out[index] = {col: _column([r[col] for r in group], s) for col, s in spec.items()}
    return out


def _column(values: list[Any], spec: dict[str, Any]) -> np.ndarray:
    dtype = spec["dtype"]
    if dtype == "object":
        return np.array(values, dtype=object)
    array = np.asarray(values, dtype=dtype)
    return array.reshape((len(values), *spec["shape"]))


def _episode(columns: dict[str, list], state_keys: list[tuple[str, int]], meta: dict[str, Any],
             tables: dict[str, dict[str, np.ndarray]], table_spec: dict[str, dict[str, Any]], index: int,
             has_labels: bool | None) -> Episode:
    """One olaf episode from its frame columns. ``has_labels``: whether the olaf dataset exported had
    ``intv_labels`` (None: not an olaf export; its own ``intv_label`` or intervention flag is used)."""
    n = len(columns["action"])
    order = np.argsort(np.asarray(columns["frame_index"])) if "frame_index" in columns else np.arange(n)
    col = {k: [v[i] for i in order] for k, v in columns.items()}
    state = np.asarray(col["observation.state"], dtype=np.float64).reshape(n, -1)
    dims = sum(d for _, d in state_keys)
    if state.shape[1] != dims:
        raise DatasetError(f"episode {index}: observation.state has {state.shape[1]} values, its names say {dims}")
    last = meta.get("olaf/last_next_state")
    last_state = np.asarray(last, dtype=np.float64) if last is not None else state[-1]
    nxt = np.concatenate([state[1:], last_state[None]], axis=0)
    obs, next_obs, at = {}, {}, 0
    for key, dim in state_keys:
        obs[key], next_obs[key] = state[:, at:at + dim], nxt[:, at:at + dim]
        at += dim
    modes = (np.asarray(col["action_mode"], dtype=np.int8).reshape(n) if "action_mode" in col
             else np.zeros(n, dtype=np.int8))
    dones = np.asarray(col["next.done"], dtype=np.int64) if "next.done" in col else np.r_[np.zeros(n - 1), 1].astype(
        np.int64)
    extras: dict[str, np.ndarray] = {}
    flag = next((k for k in INTERVENTION_COLUMNS if k in col), None)
    if has_labels is True or (has_labels is None and "intv_label" in col):
        extras[INTV_LABELS_KEY] = np.asarray(col["intv_label"], dtype=np.int64)
    elif has_labels is None and flag:
        # recorded with lerobot's DAgger or HIL-SERL: who acted is all it says (no pre-intervention steps)
        acted = np.asarray(col[flag], dtype=bool).reshape(n)
        extras[INTV_LABELS_KEY] = np.where(acted, int(IntvLabel.INTERVENTION), int(IntvLabel.ROBOT)).astype(np.int64)
        if "action_mode" not in col:
            modes = np.where(acted, int(ActionMode.INTERVENTION), int(ActionMode.ROBOT)).astype(np.int8)
    for key in RELABEL_KEYS:
        if key in col:
            value = np.asarray(col[key])
            extras[key] = value.astype(np.float64) if value.ndim == 2 else value.astype(
                np.int8 if key == "relabel_status" else np.int64)
    attrs = json.loads(meta["olaf/attrs"]) if meta.get("olaf/attrs") else {"source": "lerobot",
                                                                           "lerobot_episode_index": index}
    ep_tables = {}
    for name, spec in table_spec.items():
        rows = tables.get(name) or {}
        ep_tables[name] = rows if rows else {c: _column([], s) for c, s in spec.items()}
    return Episode(
        obs=obs, next_obs=next_obs, actions=np.asarray(col["action"], dtype=np.float64).reshape(n, ACTION_DIM),
        rewards=np.asarray(col.get("next.reward", np.zeros(n)), dtype=np.float64), dones=dones,
        states=np.asarray(col["sim_state"], dtype=np.float64).reshape(n, -1) if "sim_state" in col
        else np.zeros((n, 0)), action_modes=modes, attrs=attrs, extras=extras, tables=ep_tables)
