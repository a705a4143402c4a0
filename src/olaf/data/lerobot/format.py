"""The LeRobotDataset v3.0 layout as lerobot 0.4.4 writes it: file paths, feature names, and the
optional libraries that read and write it (imported only when used)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from olaf.errors import DatasetError, OlafError

CODEBASE_VERSION = "v3.0"
DEFAULT_FPS = 20  # robosuite's control rate in our tasks
CHUNKS_SIZE = 1000  # files per chunk folder (lerobot's default)
DATA_FILE_MB = 100  # lerobot's defaults for when a new file is started
VIDEO_FILE_MB = 200
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
IMAGES_PREFIX = "observation.images."
ACTION_NAMES = ["dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"]
RELABEL_KEYS = ("relabel_status", "relabel_candidate", "relabel_original_actions")
# lerobot's per-frame "a person acted" flag: lerobot 0.4.4 records it (HIL-SERL's gym_manipulator)
# as complementary_info.is_intervention, and olaf writes that name; "intervention" is what olaf's
# exports called it before 2026-12-18, still read.
INTERVENTION_FEATURE = "complementary_info.is_intervention"
INTERVENTION_COLUMNS = (INTERVENTION_FEATURE, "intervention")
INSTALL_HINT = "LeRobot export and import need pyarrow (and PyAV for videos): pip install 'olaf[lerobot]'"


def pyarrow_modules():
    """(pyarrow, pyarrow.parquet), or one line saying how to install them."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise OlafError(INSTALL_HINT) from None
    return pa, pq


def av_module():
    try:
        import av
    except ImportError:
        raise OlafError(INSTALL_HINT + " (or pass --no-videos)") from None
    return av


def camera_name(obs_key: str) -> str:
    """olaf's image observation ``agentview_image`` is LeRobot's ``observation.images.agentview``."""
    return obs_key.removesuffix("_image")


def image_obs_key(feature: str) -> str:
    """The olaf observation key for a LeRobot camera feature (``observation.images.front`` ->
    ``front_image``; olaf's image keys end in ``_image``)."""
    return feature.removeprefix(IMAGES_PREFIX).replace(".", "_") + "_image"


def read_info(folder: str | Path) -> dict[str, Any]:
    """A LeRobotDataset folder's ``meta/info.json``, checked for the version olaf reads."""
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
