"""The dataset layout: robomimic's HDF5 layout plus olaf's labels, versioned.

robomimic's part (readable by robomimic as it is)::

    data                       attrs: total (int), env_args (JSON: env_name, env_type, env_kwargs)
    data/demo_<i>              attrs: num_samples (int)
        obs/<key>, next_obs/<key>, actions (T, 7), rewards (T,), dones (T,), states (T, S)

olaf's part: root attr ``olaf_schema_version``; per episode ``action_modes`` (T,) int8 with
:class:`ActionMode` values, and episode attrs (seed, success, source, ...). Later stages add
per-step labels (``intv_labels``, :class:`IntvLabel`) and a ``corrections`` group with one row
per stop (:data:`CORRECTION_FIELDS`).
"""

from __future__ import annotations

from enum import IntEnum

SCHEMA_VERSION = 1
SCHEMA_ATTR = "olaf_schema_version"
EPISODE_PREFIX = "demo_"
REQUIRED_EPISODE_KEYS = ("obs", "next_obs", "actions", "rewards", "dones", "states", "action_modes")


class ActionMode(IntEnum):
    """Who produced a step's action."""

    DEMO = -1
    ROBOT = 0
    INTERVENTION = 1


ACTION_MODE_VALUES = frozenset(int(mode) for mode in ActionMode)


class IntvLabel(IntEnum):
    """Per-step ``intv_labels``, as Sirius labels them: the K robot steps before each stop are
    pre-intervention (the region OLAF relabels and Sirius down-weights)."""

    DEMO = -1
    ROBOT = 0
    INTERVENTION = 1
    PRE_INTERVENTION = -10


INTV_LABEL_VALUES = frozenset(int(label) for label in IntvLabel)
INTV_LABELS_KEY = "intv_labels"
CORRECTIONS_KEY = "corrections"
# One row per stop: the step the robot was stopped at (the state the correction is about), the
# correction as given, its kind, the detected mistake and what the user meant (JSON).
CORRECTION_FIELDS = ("step", "text", "kind", "mistake", "intent", "onset", "delay")


def episode_name(index: int) -> str:
    return f"{EPISODE_PREFIX}{index}"


def episode_index(name: str) -> int:
    return int(name[len(EPISODE_PREFIX):])
