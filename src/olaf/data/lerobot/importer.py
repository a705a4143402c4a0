"""Read a LeRobotDataset v3.0 folder into an olaf dataset (HDF5).

An olaf export comes back as it was (its ``olaf`` columns and info.json entry say how). A dataset
lerobot made becomes: ``observation.state`` -> obs ``state``, each camera
``observation.images.<name>`` (video or image) -> obs ``<name>_image`` (uint8, H x W x 3),
lerobot's intervention flag -> action modes and intervention labels; each episode's task text
(meta/tasks.parquet via its frames' ``task_index``) -> episode attr ``tasks``; the folder's fps ->
data attr ``fps``, and the observation keys it has -> data attr ``olaf_obs_keys``, which
``olaf train`` uses when no ``obs_keys`` are set. Such data has no simulator states, so it can be
trained on but not relabeled (relabeling restores the simulator at each stop).

The file is written under a temporary name in OUT's folder and moved onto OUT only when complete:
a failed import leaves nothing behind (and an older OUT as it was).
"""

from __future__ import annotations

import io
import json
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from olaf.data.episode import Episode
from olaf.data.hdf5 import DatasetWriter, check_output_path, staged_output
from olaf.data.interactions import INTV_LABELS_KEY, IntvLabel
from olaf.data.lerobot.format import (
    IMAGES_PREFIX,
    INTERVENTION_COLUMNS,
    RELABEL_KEYS,
    camera_name,
    image_obs_key,
    pyarrow_modules,
    read_info,
)
from olaf.data.lerobot.video import VideoReader
from olaf.data.schema import ACTION_DIM, INCOMPLETE_ATTR, OBS_KEYS_ATTR, ActionMode
from olaf.errors import DatasetError


@dataclass
class ImportReport:
    out: Path
    episodes: int
    frames: int
    skipped: list[str]  # camera features not imported (``cameras=False``)
    seconds: float


@dataclass
class _Source:
    """What a folder holds, read before anything is written."""

    folder: Path
    info: dict[str, Any]
    state_keys: list[tuple[str, int]]
    cameras: dict[str, str]  # LeRobot feature -> olaf obs key
    episodes: dict[int, dict[str, Any]]  # episode_index -> its row of meta/episodes
    tasks: dict[int, str]  # task_index -> text
    data_files: list[Path]

    @property
    def olaf(self) -> dict[str, Any]:
        return self.info.get("olaf") or {}


def import_lerobot(folder: str | Path, out: str | Path, overwrite: bool = False, cameras: bool = True,
                   progress: Callable[[int, int], None] | None = None) -> ImportReport:
    """Read a LeRobotDataset v3.0 folder into the olaf dataset ``out``. Refused: another format
    version, no ``observation.state``, an ``action`` that is not 7 floats (olaf's
    [dx dy dz droll dpitch dyaw gripper] end-effector deltas). ``cameras=False`` leaves the
    cameras out (they are named in the report)."""
    start = time.perf_counter()
    out = Path(out)
    source = _read_source(Path(folder), cameras)
    check_output_path(out, overwrite)
    info, olaf = source.info, source.olaf
    env_args = olaf.get("env_args") or {"env_name": f"lerobot:{info.get('robot_type') or 'unknown'}", "env_type": 0,
                                        "env_kwargs": {}}
    attrs = {k: v for k, v in (olaf.get("data_attrs") or {}).items() if k != INCOMPLETE_ATTR}
    if info.get("fps") is not None:
        attrs["fps"] = info["fps"]
    attrs["lerobot_tasks"] = [source.tasks[i] for i in sorted(source.tasks)]
    if not olaf:
        attrs[OBS_KEYS_ATTR] = [key for key, _ in source.state_keys] + list(source.cameras.values())
    tables = {name: _read_table(source.folder, name, cols) for name, cols in (olaf.get("tables") or {}).items()}
    videos = {feat: VideoReader(source.folder, feat) for feat in source.cameras
              if info["features"][feat].get("dtype") == "video"}
    count = frames = 0
    total = int(info.get("total_episodes", len(source.episodes)))
    try:
        with staged_output(out) as tmp, DatasetWriter(tmp, env_args, overwrite=True, attrs=attrs) as writer:
            for index, columns in _episodes_of(source):
                episode = _episode(columns, source, index, {t: rows.get(index, {}) for t, rows in tables.items()})
                episode.obs.update(_images(columns, source, index, videos))
                for key in source.cameras.values():
                    episode.next_obs[key] = np.concatenate([episode.obs[key][1:], episode.obs[key][-1:]])
                writer.add(episode)
                count += 1
                frames += len(episode)
                if progress:
                    progress(count, total)
    finally:
        for reader in videos.values():
            reader.close()
    skipped = sorted(k for k, v in info["features"].items() if v.get("dtype") in ("video", "image")
                     and k not in source.cameras)
    return ImportReport(out, count, frames, skipped, time.perf_counter() - start)


def _read_source(folder: Path, cameras: bool) -> _Source:
    _, pq = pyarrow_modules()
    info = read_info(folder)
    features = info["features"]
    if "observation.state" not in features:
        raise DatasetError(f"{folder}: no 'observation.state' feature; olaf needs low-dim state "
                           f"(features: {', '.join(sorted(features))})")
    action = features.get("action")
    if action is None or list(action.get("shape", [])) != [ACTION_DIM] or action.get("dtype") not in (
            "float32", "float64"):
        raise DatasetError(f"{folder}: 'action' is {action and (action.get('dtype'), action.get('shape'))}; olaf's "
                           f"action is {ACTION_DIM} floats (dx dy dz droll dpitch dyaw gripper, end-effector deltas), "
                           "so this dataset's actions cannot be trained or relabeled as olaf's")
    olaf = info.get("olaf") or {}
    if olaf.get("state_keys"):
        state_keys = [(k, int(d)) for k, d in olaf["state_keys"]]
    else:
        state_keys = [("state", int(features["observation.state"]["shape"][0]))]
    exported = {f"{IMAGES_PREFIX}{camera_name(key)}": key for key, _ in olaf.get("image_keys") or []}
    chosen = {feat: exported.get(feat, image_obs_key(feat)) for feat, spec in sorted(features.items())
              if spec.get("dtype") in ("video", "image")} if cameras else {}
    data_files = sorted((folder / "data").glob("chunk-*/file-*.parquet"))
    if not data_files:
        raise DatasetError(f"{folder}: no data/chunk-*/file-*.parquet (the frames)")
    return _Source(folder, info, state_keys, chosen, _episode_meta(folder, pq, list(chosen)), _tasks(folder, pq),
                   data_files)


def _parquet(path: Path, pq, columns: list[str] | None = None):
    """A Parquet file's table, or one error naming the file."""
    try:
        if columns is None:
            return pq.read_table(path)
        names = pq.read_schema(path).names
        return pq.read_table(path, columns=[c for c in columns if c in names])
    except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise DatasetError(f"{path}: not a readable Parquet file ({exc})") from None


def _episode_meta(folder: Path, pq, cameras: list[str]) -> dict[int, dict[str, Any]]:
    files = sorted((folder / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        raise DatasetError(f"{folder}: no meta/episodes/chunk-*/file-*.parquet, not a LeRobotDataset v3.0 folder")
    wanted = ["episode_index", "length", "tasks", "olaf/attrs", "olaf/last_next_state", "olaf/name"]
    wanted += [f"videos/{feat}/{col}" for feat in cameras for col in ("chunk_index", "file_index", "from_timestamp")]
    rows = {}
    for path in files:
        for row in _parquet(path, pq, wanted).to_pylist():
            rows[int(row["episode_index"])] = row
    return rows


def _tasks(folder: Path, pq) -> dict[int, str]:
    """meta/tasks.parquet: task_index -> text (lerobot keeps the text as the table's index)."""
    path = folder / "meta" / "tasks.parquet"
    if not path.exists():
        return {}
    frame = _parquet(path, pq).to_pandas()
    texts = frame["task"] if "task" in frame.columns else frame.index
    return {int(i): str(text) for i, text in zip(frame["task_index"], texts)}


def _episodes_of(source: _Source) -> Iterator[tuple[int, dict[str, list]]]:
    """Each episode's frame columns, streaming the data files in order (episodes are contiguous)."""
    pa, pq = pyarrow_modules()
    current, columns = None, None
    for path in source.data_files:
        try:
            parquet = pq.ParquetFile(path)
            names = [n for n in parquet.schema_arrow.names if not n.startswith(IMAGES_PREFIX) or n in source.cameras]
            batches = parquet.iter_batches(columns=names, batch_size=1024)
            for batch in batches:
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
        except (OSError, pa.ArrowException) as exc:
            raise DatasetError(f"{path}: not a readable Parquet file ({exc})") from None
        except KeyError as exc:
            raise DatasetError(f"{path}: has no {exc} column") from None
    if columns is not None:
        yield current, columns


def _read_table(folder: Path, name: str, spec: dict[str, dict[str, Any]]) -> dict[int, dict[str, np.ndarray]]:
    _, pq = pyarrow_modules()
    path = folder / "meta" / f"olaf_{name}.parquet"
    out: dict[int, dict[str, np.ndarray]] = {}
    if not path.exists():
        return out
    grouped: dict[int, list[dict[str, Any]]] = {}
    for row in _parquet(path, pq).to_pylist():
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


def _order(columns: dict[str, list]) -> np.ndarray:
    n = len(columns["action"])
    return np.argsort(np.asarray(columns["frame_index"]), kind="stable") if "frame_index" in columns else np.arange(n)


def _images(columns: dict[str, list], source: _Source, index: int,
            videos: dict[str, VideoReader]) -> dict[str, np.ndarray]:
    """The episode's camera frames: decoded from its video at its frames' timestamps, or its PNGs."""
    order = _order(columns)
    out = {}
    for feat, key in source.cameras.items():
        if feat in videos:
            meta = source.episodes.get(index) or {}
            prefix = f"videos/{feat}"
            if meta.get(f"{prefix}/from_timestamp") is None:
                raise DatasetError(f"{source.folder}: episode {index} has no {prefix}/from_timestamp in "
                                   "meta/episodes")
            stamps = (np.asarray(columns["timestamp"], dtype=np.float64)[order] if "timestamp" in columns
                      else np.arange(len(order)) / float(source.info["fps"]))
            out[key] = videos[feat].frames(int(meta[f"{prefix}/chunk_index"]), int(meta[f"{prefix}/file_index"]),
                                           float(meta[f"{prefix}/from_timestamp"]) + stamps)
        else:
            out[key] = np.stack([_png(columns[feat][i], source.folder, feat, index) for i in order])
    return out


def _png(value: dict[str, Any] | None, folder: Path, feat: str, index: int) -> np.ndarray:
    from PIL import Image

    data = (value or {}).get("bytes")
    if data is None and (value or {}).get("path"):
        data = (folder / value["path"]).read_bytes()
    if data is None:
        raise DatasetError(f"{folder}: episode {index}: {feat} has a frame with no image bytes")
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=np.uint8)


def _episode(columns: dict[str, list], source: _Source, index: int,
             tables: dict[str, dict[str, np.ndarray]]) -> Episode:
    """One olaf episode from its frame columns (cameras aside). An olaf export says whether it had
    ``intv_labels``; any other dataset's own ``intv_label`` or intervention flag is used."""
    olaf, meta = source.olaf, source.episodes.get(index, {})
    has_labels = olaf.get("has_labels") if olaf else None
    n = len(columns["action"])
    order = _order(columns)
    col = {k: [v[i] for i in order] for k, v in columns.items() if not k.startswith(IMAGES_PREFIX)}
    state = np.asarray(col["observation.state"], dtype=np.float64).reshape(n, -1)
    dims = sum(d for _, d in source.state_keys)
    if state.shape[1] != dims:
        raise DatasetError(f"episode {index}: observation.state has {state.shape[1]} values, its names say {dims}")
    last = meta.get("olaf/last_next_state")
    last_state = np.asarray(last, dtype=np.float64) if last is not None else state[-1]
    nxt = np.concatenate([state[1:], last_state[None]], axis=0)
    obs, next_obs, at = {}, {}, 0
    for key, dim in source.state_keys:
        obs[key], next_obs[key] = state[:, at:at + dim], nxt[:, at:at + dim]
        at += dim
    modes = (np.asarray(col["action_mode"], dtype=np.int8).reshape(n) if "action_mode" in col
             else np.zeros(n, dtype=np.int8))
    dones = np.asarray(col["next.done"], dtype=np.int64).reshape(n) if "next.done" in col else np.r_[
        np.zeros(n - 1), 1].astype(np.int64)
    extras: dict[str, np.ndarray] = {}
    flag = next((k for k in INTERVENTION_COLUMNS if k in col), None)
    if has_labels is True or (has_labels is None and "intv_label" in col):
        extras[INTV_LABELS_KEY] = np.asarray(col["intv_label"], dtype=np.int64).reshape(n)
    elif has_labels is None and flag:
        # recorded with lerobot's human-in-the-loop tools: who acted is all it says (no pre-intervention steps)
        acted = np.asarray(col[flag], dtype=bool).reshape(n)
        extras[INTV_LABELS_KEY] = np.where(acted, int(IntvLabel.INTERVENTION), int(IntvLabel.ROBOT)).astype(np.int64)
        if "action_mode" not in col:
            modes = np.where(acted, int(ActionMode.INTERVENTION), int(ActionMode.ROBOT)).astype(np.int8)
    for key in RELABEL_KEYS:
        if key in col:
            value = np.asarray(col[key])
            extras[key] = value.astype(np.float64) if value.ndim == 2 else value.astype(
                np.int8 if key == "relabel_status" else np.int64)
    if meta.get("olaf/attrs"):
        attrs = json.loads(meta["olaf/attrs"])
    else:
        attrs = {"source": "lerobot", "lerobot_episode_index": index, "tasks": _episode_tasks(col, meta, source)}
    ep_tables = {}
    for name, spec in (olaf.get("tables") or {}).items():
        rows = tables.get(name) or {}
        ep_tables[name] = rows if rows else {c: _column([], s) for c, s in spec.items()}
    return Episode(
        obs=obs, next_obs=next_obs, actions=np.asarray(col["action"], dtype=np.float64).reshape(n, ACTION_DIM),
        rewards=np.asarray(col.get("next.reward", np.zeros(n)), dtype=np.float64).reshape(n), dones=dones,
        states=np.asarray(col["sim_state"], dtype=np.float64).reshape(n, -1) if "sim_state" in col
        else np.zeros((n, 0)), action_modes=modes, attrs=attrs, extras=extras, tables=ep_tables)


def _episode_tasks(col: dict[str, list], meta: dict[str, Any], source: _Source) -> list[str]:
    """The texts of the tasks an episode's frames carry, in order (lerobot's episodes table lists
    them too: its list where the frames have no ``task_index`` the tasks table knows)."""
    indices = [int(i) for i in np.asarray(col.get("task_index", [])).reshape(-1)]
    if indices and all(i in source.tasks for i in indices):
        return [source.tasks[i] for i in dict.fromkeys(indices)]
    return [str(t) for t in meta.get("tasks") or []]
