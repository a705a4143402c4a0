"""What robomimic (0.3.0) reads from an olaf file, owned here: the environment metadata and the
train / valid filter keys.

- ``data.attrs["env_args"]``: robomimic rebuilds the environment with
  ``EnvUtils.create_env_from_metadata(env_meta)``, which reads ``env_name``, ``type``
  (``EB.EnvType``: 1 robosuite, 2 gym, 3 iGibson) and ``env_kwargs``. olaf's task envs write
  ``env_type`` (olaf's older name for it) and the ``olaf`` task config beside them; every file gets
  both names, and a file written before 2026-12-18 (``env_type`` only) reads as if it had both;
  a robosuite env's also gets ``env_version`` (robomimic checks it against its robosuite's).
- ``mask/train`` and ``mask/valid``: datasets of byte-string episode names, as robomimic's
  ``scripts/split_train_val.py`` writes them and ``SequenceDataset(filter_by_attribute=...)`` reads
  them. The split is that script's with its defaults: ``int(0.1 * n)`` episodes (10%, rounded down,
  so a file of fewer than 10 keeps every episode in train) drawn with ``np.random.seed(0)`` over the
  sorted names; the same episodes always give the same split.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Sequence
from typing import Any

import h5py
import numpy as np

ROBOSUITE_TYPE = 1  # robomimic's EB.EnvType.ROBOSUITE_TYPE
MASK_GROUP = "mask"
TRAIN_MASK, VALID_MASK = "train", "valid"
VALID_RATIO = 0.1  # split_train_val.py's default --ratio
SPLIT_SEED = 0  # split_train_val.py's np.random.seed(0)


def robomimic_env_args(env_args: dict[str, Any]) -> dict[str, Any]:
    """``env_args`` with both ``type`` (robomimic's key) and ``env_type`` (olaf's), whichever it had."""
    out = dict(env_args)
    kind = out.get("type", out.get("env_type"))
    if kind is not None:
        out.setdefault("type", kind)
        out.setdefault("env_type", kind)
    return out


def written_env_args(env_args: dict[str, Any]) -> dict[str, Any]:
    """``env_args`` as a file stores them: both type names and, for a robosuite env that does not
    say, ``env_version`` (the robosuite release installed when the file is written), which
    robomimic compares with its own to warn of a mismatch."""
    out = robomimic_env_args(env_args)
    if out.get("type") == ROBOSUITE_TYPE and "env_version" not in out:
        try:
            out["env_version"] = importlib.metadata.version("robosuite")
        except importlib.metadata.PackageNotFoundError:
            pass
    return out


def train_valid_split(names: Sequence[str]) -> tuple[list[str], list[str]]:
    """(train, valid) episode names: robomimic's ``split_train_val.py`` with its defaults."""
    demos = sorted(names)
    valid = np.zeros(len(demos))
    valid[:int(VALID_RATIO * len(demos))] = 1.0
    np.random.RandomState(SPLIT_SEED).shuffle(valid)
    return ([d for d, v in zip(demos, valid) if not v], [d for d, v in zip(demos, valid) if v])


def write_masks(root: h5py.File, names: Sequence[str]) -> None:
    """``mask/train`` and ``mask/valid`` for the episodes ``names`` (the file is being written)."""
    group = root.require_group(MASK_GROUP)
    for key, subset in zip((TRAIN_MASK, VALID_MASK), train_valid_split(names)):
        if key in group:
            del group[key]
        group.create_dataset(key, data=np.array(subset, dtype="S"))


def mask_problems(root: h5py.File, names: Sequence[str]) -> list[str]:
    """What is wrong with a file's filter keys: each must list episodes the file has, as byte strings;
    train and valid must not share one and together must list them all. No ``mask`` group (a file
    written before 2026-12-18) is fine."""
    if MASK_GROUP not in root:
        return []
    group = root[MASK_GROUP]
    if not isinstance(group, h5py.Group):
        return [f"{MASK_GROUP!r} is a dataset, not a group of filter keys"]
    problems, sets = [], {}
    for key in group:
        item = group[key]
        where = f"{MASK_GROUP}/{key}"
        if not isinstance(item, h5py.Dataset) or item.ndim != 1 or item.dtype.kind != "S":
            problems.append(f"{where}: expected a list of episode names as byte strings, got "
                            f"{getattr(item, 'dtype', 'a group')}")
            continue
        listed = [value.decode("utf-8", "replace") for value in item[()]]
        unknown = sorted(set(listed) - set(names))
        if unknown:
            problems.append(f"{where}: names episodes the file does not have: {unknown[:5]}")
        sets[key] = set(listed)
    if TRAIN_MASK in sets and VALID_MASK in sets:
        both = sorted(sets[TRAIN_MASK] & sets[VALID_MASK])
        if both:
            problems.append(f"{both[:5]} are in both {MASK_GROUP}/{TRAIN_MASK} and {MASK_GROUP}/{VALID_MASK}")
        missing = sorted(set(names) - sets[TRAIN_MASK] - sets[VALID_MASK])
        if missing:
            problems.append(f"{missing[:5]} are in no mask ({MASK_GROUP}/{TRAIN_MASK} and "
                            f"{MASK_GROUP}/{VALID_MASK} must list every episode)")
    return problems
