"""``olaf validate``: check a dataset's layout, shapes, dtypes, values and labels."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from olaf.data.hdf5 import decode_attr, episode_digest, open_dataset
from olaf.data.interactions import CORRECTION_FIELDS, CORRECTIONS_KEY, INTV_LABEL_VALUES, INTV_LABELS_KEY
from olaf.data.robomimic import mask_problems
from olaf.data.schema import (
    ACTION_DIM,
    ACTION_MODE_VALUES,
    DIGEST_ATTR,
    EPISODE_PREFIX,
    INCOMPLETE_ATTR,
    REQUIRED_EPISODE_KEYS,
    SCHEMA_ATTR,
    SCHEMA_VERSION,
)
from olaf.errors import DatasetError

MAX_PROBLEMS = 20


@dataclass
class ValidationReport:
    path: str
    episodes: int = 0
    samples: int = 0
    obs_keys: dict[str, tuple[int, ...]] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    incomplete: str = ""  # why the run that wrote it stopped early ("" : it finished)

    @property
    def ok(self) -> bool:
        return not self.problems

    def summary(self) -> str:
        keys = ", ".join(f"{k}{list(v)}" for k, v in self.obs_keys.items())
        state = f"INCOMPLETE ({self.incomplete})" if self.incomplete else "OK"
        return f"{self.path}: {state}: {self.episodes} episodes, {self.samples} samples; obs: {keys}"


def _check_finite(report: ValidationReport, where: str, data: np.ndarray) -> None:
    if np.issubdtype(data.dtype, np.floating) and not np.all(np.isfinite(data)):
        bad = np.argwhere(~np.isfinite(data))[0]
        report.problems.append(f"{where}: non-finite value (NaN or inf) at index {tuple(int(i) for i in bad)}")


def _check_episode(report: ValidationReport, name: str, group: h5py.Group) -> None:
    where = f"data/{name}"
    missing = [k for k in REQUIRED_EPISODE_KEYS if k not in group]
    if missing:
        report.problems.append(f"{where}: missing {', '.join(missing)}")
        return
    if "num_samples" not in group.attrs:
        report.problems.append(f"{where}: missing attr num_samples")
        return
    n = int(group.attrs["num_samples"])
    actions = group["actions"][()]
    if actions.ndim != 2 or actions.shape != (n, ACTION_DIM):
        report.problems.append(f"{where}/actions: shape {actions.shape}, expected ({n}, {ACTION_DIM})")
    if not np.issubdtype(actions.dtype, np.floating):
        report.problems.append(f"{where}/actions: dtype {actions.dtype}, expected a float type")
    _check_finite(report, f"{where}/actions", actions)
    for key in ("rewards", "dones", "action_modes"):
        data = group[key][()]
        if data.shape != (n,):
            report.problems.append(f"{where}/{key}: shape {data.shape}, expected ({n},)")
        _check_finite(report, f"{where}/{key}", data)
    states = group["states"][()]
    if states.ndim != 2 or states.shape[0] != n:
        report.problems.append(f"{where}/states: shape {states.shape}, expected ({n}, state_dim)")
    _check_finite(report, f"{where}/states", states)
    modes = group["action_modes"][()]
    if not np.issubdtype(modes.dtype, np.integer):
        report.problems.append(f"{where}/action_modes: dtype {modes.dtype}, expected an integer type")
    bad = sorted(set(np.unique(modes).tolist()) - ACTION_MODE_VALUES)
    if bad:
        report.problems.append(f"{where}/action_modes: invalid values {bad}; allowed {sorted(ACTION_MODE_VALUES)}")
    if INTV_LABELS_KEY in group:
        labels = group[INTV_LABELS_KEY][()]
        if labels.shape != (n,):
            report.problems.append(f"{where}/{INTV_LABELS_KEY}: shape {labels.shape}, expected ({n},)")
        bad = sorted(set(np.unique(labels).tolist()) - INTV_LABEL_VALUES)
        if bad:
            report.problems.append(f"{where}/{INTV_LABELS_KEY}: invalid values {bad}; "
                                   f"allowed {sorted(INTV_LABEL_VALUES)}")
    if CORRECTIONS_KEY in group:
        _check_corrections(report, f"{where}/{CORRECTIONS_KEY}", group[CORRECTIONS_KEY], n)
    obs, next_obs = group["obs"], group["next_obs"]
    if set(obs) != set(next_obs):
        report.problems.append(f"{where}: obs keys {sorted(obs)} differ from next_obs keys {sorted(next_obs)}")
    for key in obs:
        data = obs[key][()]
        if data.shape[0] != n:
            report.problems.append(f"{where}/obs/{key}: {data.shape[0]} steps, expected {n}")
        if key in next_obs and next_obs[key].shape != data.shape:
            report.problems.append(f"{where}/next_obs/{key}: shape {next_obs[key].shape} != obs {data.shape}")
        _check_finite(report, f"{where}/obs/{key}", data)
        if key in next_obs:
            _check_finite(report, f"{where}/next_obs/{key}", next_obs[key][()])
        shape = tuple(data.shape[1:])
        if report.obs_keys.setdefault(key, shape) != shape:
            report.problems.append(f"{where}/obs/{key}: shape {shape} differs from other episodes' "
                                   f"{report.obs_keys[key]}")
    missing_keys = sorted(set(report.obs_keys) - set(obs))
    if missing_keys:
        report.problems.append(f"{where}/obs: missing keys {missing_keys} that other episodes have")
    report.samples += n


def _check_corrections(report: ValidationReport, where: str, table: h5py.Group, n: int) -> None:
    missing = [f for f in CORRECTION_FIELDS if f not in table]
    if missing:
        report.problems.append(f"{where}: missing {', '.join(missing)}")
        return
    rows = {f: table[f].shape for f in CORRECTION_FIELDS}
    if len({shape for shape in rows.values()}) != 1:
        report.problems.append(f"{where}: columns have different lengths {rows}")
        return
    steps = table["step"][()]
    if steps.size and (steps.min() < 0 or steps.max() > n):
        report.problems.append(f"{where}/step: values must be in [0, {n}], got {steps.tolist()}")
    for raw in table["intent"].asstr()[()]:
        try:
            json.loads(raw)
        except json.JSONDecodeError:
            report.problems.append(f"{where}/intent: not JSON: {raw[:60]!r}")
            break


def validate_dataset(path: str | Path) -> ValidationReport:
    """Check everything we can; the report lists each problem with where it is."""
    report = ValidationReport(path=str(path))
    with open_dataset(path) as f:
        if "data" not in f:
            report.problems.append("missing group 'data'")
            return report
        if not isinstance(f["data"], h5py.Group):
            report.problems.append("'data' is a dataset, not a group of episodes")
            return report
        try:  # a damaged file's structure fails inside h5py itself (RuntimeError, OSError)
            report.incomplete = str(decode_attr(f["data"].attrs.get(INCOMPLETE_ATTR, "")))
            data = f["data"]
            version = f.attrs.get(SCHEMA_ATTR)
            if version is None:
                report.problems.append(f"missing root attr {SCHEMA_ATTR!r} (not an olaf dataset?)")
            elif int(version) > SCHEMA_VERSION:
                report.problems.append(f"schema version {int(version)} is newer than this olaf ({SCHEMA_VERSION})")
            for attr in ("total", "env_args"):
                if attr not in data.attrs:
                    report.problems.append(f"data: missing attr {attr!r}")
            if "env_args" in data.attrs:
                try:
                    env_args = json.loads(data.attrs["env_args"])
                    if not isinstance(env_args, dict):
                        report.problems.append(f"data.attrs['env_args'] is a JSON {type(env_args).__name__}, not an "
                                               "object")
                    else:
                        for key in ("env_name", "env_kwargs"):
                            if key not in env_args:
                                report.problems.append(f"data.attrs['env_args']: missing {key!r}")
                        if "type" not in env_args and "env_type" not in env_args:
                            report.problems.append("data.attrs['env_args']: missing 'type' (robomimic's env type)")
                except json.JSONDecodeError:
                    report.problems.append("data.attrs['env_args'] is not valid JSON")
            report.problems += mask_problems(f, list(data.keys()))
            names = list(data.keys())
        except (RuntimeError, OSError, KeyError, ValueError, TypeError) as exc:
            first = str(exc).splitlines()[0] if str(exc) else ''
            report.problems.append(f"the file's structure cannot be read ({type(exc).__name__}: {first})")
            return report
        for name in names:
            if not isinstance(name, str) or not name.startswith(EPISODE_PREFIX):
                report.problems.append(f"data/{name}: unexpected entry (episodes are {EPISODE_PREFIX}<i>)")
                continue
            try:
                group = data[name]
            except (KeyError, OSError, RuntimeError) as exc:
                report.problems.append(f"data/{name}: cannot be read ({exc})")
                continue
            try:
                _check_episode(report, name, group)
                stored = group.attrs.get(DIGEST_ATTR)
                if stored is not None and episode_digest(group) != decode_attr(stored):
                    report.problems.append(f"data/{name}: checksum mismatch (the episode was altered or corrupted "
                                           "after it was written)")
            except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
                report.problems.append(f"data/{name}: cannot be read ({type(exc).__name__}: {exc})")
            report.episodes += 1
            if len(report.problems) >= MAX_PROBLEMS:
                report.problems.append("(stopped after too many problems)")
                break
        if "total" in data.attrs and report.ok and int(data.attrs["total"]) != report.samples:
            report.problems.append(f"data.attrs['total'] = {int(data.attrs['total'])}, but the episodes "
                                   f"hold {report.samples} samples")
    return report


def check_dataset(path: str | Path) -> ValidationReport:
    """Validate and raise a :class:`DatasetError` naming every problem if there is one."""
    report = validate_dataset(path)
    if not report.ok:
        raise DatasetError(f"{path}: invalid dataset:\n  " + "\n  ".join(report.problems))
    return report
