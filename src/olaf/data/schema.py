"""The dataset layout: robomimic's HDF5 layout plus olaf's labels, versioned.

robomimic's part (readable by robomimic as it is)::

    data                       attrs: total (int), env_args (JSON: env_name, type, env_kwargs)
    data/demo_<i>              attrs: num_samples (int)
        obs/<key>, next_obs/<key>, actions (T, 7), rewards (T,), dones (T,), states (T, S)
    mask/train, mask/valid     episode names (byte strings): robomimic's filter keys

(their rules live in :mod:`olaf.data.robomimic`).

olaf's part: root attr ``olaf_schema_version``; per episode ``action_modes`` (T,) int8 with
:class:`ActionMode` values, and episode attrs (seed, success, source, ...). Interaction data adds
per-step labels and a corrections table (their rules live in :mod:`olaf.data.interactions`).
"""

from __future__ import annotations

from enum import IntEnum

SCHEMA_VERSION = 1
SCHEMA_ATTR = "olaf_schema_version"
EPISODE_PREFIX = "demo_"
DIGEST_ATTR = "olaf_sha256"  # episode attr: sha256 of the episode as stored (olaf.data.hdf5.episode_digest)
# data attr: why the dataset holds fewer episodes than its run meant to write (absent: complete)
INCOMPLETE_ATTR = "olaf_incomplete"
STILL_RUNNING = "the run writing it has not finished, or was killed"
# data attr (JSON list): the observation keys to train on when none are set; an imported LeRobot
# dataset's own (absent: the policy's defaults)
OBS_KEYS_ATTR = "olaf_obs_keys"
ACTION_DIM = 7  # [dx, dy, dz, droll, dpitch, dyaw, grip]
REQUIRED_EPISODE_KEYS = ("obs", "next_obs", "actions", "rewards", "dones", "states", "action_modes")


class ActionMode(IntEnum):
    """Who produced a step's action."""

    DEMO = -1
    ROBOT = 0
    INTERVENTION = 1


ACTION_MODE_VALUES = frozenset(int(mode) for mode in ActionMode)


def episode_name(index: int) -> str:
    return f"{EPISODE_PREFIX}{index}"


def episode_index(name: str) -> int:
    return int(name[len(EPISODE_PREFIX):])
