"""Write an olaf dataset as a LeRobotDataset v3.0 folder (the layout: :mod:`olaf.data.lerobot`).

Export streams: one episode in memory at a time (data and episode rows are appended to Parquet
writers; video encoders stay open across episodes). Everything is written into a temporary folder
beside OUT and renamed at the end, so OUT is either complete or absent.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from olaf.data.episode import Episode
from olaf.data.hdf5 import decode_attr, env_args_of, episode_names, open_dataset, read_episode, writable_parent
from olaf.data.interactions import INTV_LABELS_KEY
from olaf.data.lerobot.format import (
    ACTION_NAMES,
    CHUNKS_SIZE,
    CODEBASE_VERSION,
    DATA_FILE_MB,
    DATA_PATH,
    DEFAULT_FPS,
    EPISODES_PATH,
    INTERVENTION_FEATURE,
    RELABEL_KEYS,
    VIDEO_FILE_MB,
    VIDEO_PATH,
    av_module,
    camera_name,
    pyarrow_modules,
)
from olaf.data.lerobot.parquet import ParquetFiles
from olaf.data.lerobot.stats import RunningStats, feature_stats, listed
from olaf.data.lerobot.video import VideoEncoder
from olaf.data.schema import ACTION_DIM, ActionMode
from olaf.errors import DatasetError, OlafError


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
        features[INTERVENTION_FEATURE] = {"dtype": "bool", "shape": [1], "names": None}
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


def _table_rows(columns: dict[str, np.ndarray], episode_index: int, length: int, fps: int) -> list[dict[str, Any]]:
    """One row per table row, with ``episode_index`` and, where the table has a ``step``, the
    ``frame_index`` and ``timestamp`` of the frame it joins to. A stop that ends the episode has
    step == length, one past the last frame: it joins to the last frame, and ``step`` keeps the
    true value (the import restores it from there)."""
    rows = []
    for i in range(len(next(iter(columns.values()))) if columns else 0):
        row: dict[str, Any] = {"episode_index": episode_index}
        for col, values in columns.items():
            value = values[i]
            row[col] = value.tolist() if isinstance(value, np.ndarray) else (
                value.item() if isinstance(value, np.generic) else value)
        if "step" in columns:
            row["frame_index"] = min(int(columns["step"][i]), length - 1)
            row["timestamp"] = row["frame_index"] / fps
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
    pa, pq = pyarrow_modules()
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
            av_module()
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
    value = decode_attr(value)
    return value if isinstance(value, (dict, list, str, int, float, bool)) or value is None else str(value)


def _write(f, names, first, layout, features, root, task_text, fps, videos, robot_type, olaf_meta, progress,
           pa, pq) -> ExportReport:
    frame_features = {k: v for k, v in features.items() if v["dtype"] != "video"}
    schema = pa.schema([(k, _arrow_type(pa, v)) for k, v in frame_features.items()])
    data_files = ParquetFiles(root, DATA_PATH, schema, DATA_FILE_MB)
    cams = [(key, f"observation.images.{camera_name(key)}", shape) for key, shape in layout.image_keys]
    encoders = {feat: VideoEncoder(root, feat, fps, shape) for _, feat, shape in cams} if videos else {}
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
                tables[table] += _table_rows(episode.tables.get(table, {}), i, n, fps)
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
    (root / "meta/stats.json").write_text(json.dumps({k: listed(s.result()) for k, s in dataset_stats.items()},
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
        INTERVENTION_FEATURE: np.asarray(episode.action_modes) == int(ActionMode.INTERVENTION),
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
        files = ParquetFiles(root, EPISODES_PATH, table.schema, DATA_FILE_MB, group_rows=64)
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
