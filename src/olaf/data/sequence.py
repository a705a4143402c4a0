"""Training samples from one or more datasets: observation histories, actions and weights.

Everything is loaded into memory once (low-dim data is small; images stay uint8) and a sample
is an index into the concatenated steps. A sample's history is the ``history`` steps ending at
it, padded at the episode's start by repeating its first observation (as robomimic does).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from olaf.data.hdf5 import decode_attr, env_args_of, episode_names, open_dataset
from olaf.data.interactions import INTV_LABELS_KEY, STATUS_KEY, IntvLabel, RelabelStatus
from olaf.data.schema import INCOMPLETE_ATTR, OBS_KEYS_ATTR, ActionMode
from olaf.data.validate import check_dataset
from olaf.errors import ConfigError, DatasetError

WEIGHTS_KEY = "weights"


def recorded_obs_keys(path: str | Path) -> list[str] | None:
    """The observation keys a dataset says to train on by default (an imported LeRobot dataset's
    own), or None where it says nothing (the policy's defaults apply)."""
    with open_dataset(path) as f:
        value = f["data"].attrs.get(OBS_KEYS_ATTR) if "data" in f else None
    if value is None:
        return None
    keys = decode_attr(value)
    if not (isinstance(keys, list) and keys and all(isinstance(k, str) for k in keys)):
        raise DatasetError(f"{path}: data.attrs[{OBS_KEYS_ATTR!r}] is {value!r}, not a list of observation keys")
    return keys


def step_labels(group) -> np.ndarray:
    """An episode's ``intv_labels``; episodes without them (demos) are labeled by who acted."""
    if INTV_LABELS_KEY in group:
        return group[INTV_LABELS_KEY][()].astype(np.int64)
    modes = group["action_modes"][()]
    return np.select([modes == int(ActionMode.DEMO), modes == int(ActionMode.INTERVENTION)],
                     [int(IntvLabel.DEMO), int(IntvLabel.INTERVENTION)], int(IntvLabel.ROBOT)).astype(np.int64)


class SequenceDataset:
    def __init__(self, paths: Sequence[str | Path], obs_keys: Sequence[str], history: int,
                 dataset_weights: Sequence[float] | None = None, allow_incomplete: bool = False) -> None:
        if not paths:
            raise DatasetError("no datasets given")
        if history < 1:
            raise ConfigError(f"history must be >= 1, got {history}")
        dataset_weights = list(dataset_weights or [1.0] * len(paths))
        if len(dataset_weights) != len(paths):
            raise ConfigError("dataset_weights must give one weight per dataset")
        self.obs_keys = tuple(obs_keys)
        self.history = history
        self.paths = [str(p) for p in paths]
        obs: dict[str, list[np.ndarray]] = {k: [] for k in self.obs_keys}
        actions, weights, starts, labels, status = [], [], [], [], []
        self.task: str | None = None
        self.env_args: dict | None = None
        offset = 0
        for path, scale in zip(paths, dataset_weights):
            check_dataset(path)  # layout, shapes, NaN/inf, labels, checksums: one clear error, not a traceback
            with open_dataset(path) as f:
                reason = f["data"].attrs.get(INCOMPLETE_ATTR) if "data" in f else None
                if reason is not None and not allow_incomplete:
                    raise DatasetError(f"{path} is incomplete ({decode_attr(reason)}); train on the episodes it "
                                       "holds with --allow-incomplete, or finish the run that writes it")
                args = env_args_of(f)
                task = args.get("olaf", {}).get("task", args.get("env_name"))
                if self.task is None:
                    self.task, self.env_args = task, args
                elif task != self.task:
                    raise DatasetError(f"{path} is for task {task!r}, but {self.paths[0]} is for {self.task!r}")
                for name in episode_names(f):
                    group = f["data"][name]
                    missing = [k for k in self.obs_keys if k not in group["obs"]]
                    if missing:
                        has = json.dumps(sorted(group["obs"]))
                        raise DatasetError(f"{path}: data/{name}/obs lacks {missing} (has {has}); to train on "
                                           f"what it has, pass --set 'obs_keys={has}'")
                    n = int(group.attrs["num_samples"])
                    for key in self.obs_keys:
                        obs[key].append(group["obs"][key][()])
                    actions.append(group["actions"][()].astype(np.float32))
                    w = group[WEIGHTS_KEY][()] if WEIGHTS_KEY in group else np.ones(n)
                    weights.append(np.asarray(w, dtype=np.float64) * scale)
                    labels.append(step_labels(group))
                    status.append(group[STATUS_KEY][()].astype(np.int64) if STATUS_KEY in group
                                  else np.full(n, int(RelabelStatus.UNTOUCHED), dtype=np.int64))
                    starts.append(np.full(n, offset))
                    offset += n
        if offset == 0:
            raise DatasetError(f"{', '.join(self.paths)}: no samples")
        self.obs = {k: np.concatenate(v) for k, v in obs.items()}
        self.actions = np.concatenate(actions)
        self.weights = np.concatenate(weights)
        self.labels = np.concatenate(labels)  # intv_labels per sample (demos -1)
        self.status = np.concatenate(status)  # relabel_status per sample
        if np.any(self.weights < 0) or not np.all(np.isfinite(self.weights)):
            raise DatasetError("sample weights must be finite and >= 0")
        episode_start = np.concatenate(starts)
        steps = np.arange(offset)
        offsets = np.arange(-history + 1, 1)
        self.windows = np.maximum(steps[:, None] + offsets[None, :], episode_start[:, None])

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    @property
    def obs_shapes(self) -> dict[str, tuple[int, ...]]:
        return {k: tuple(v.shape[1:]) for k, v in self.obs.items()}

    def batch(self, index: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """(obs histories (B, history, ...), actions (B, 7), weights (B,)) for sample indices."""
        window = self.windows[index]
        return ({k: v[window] for k, v in self.obs.items()}, self.actions[index], self.weights[index])
