#!/usr/bin/env bash
# Checks that robomimic (0.3.0, the release on PyPI) reads an olaf demo file as its own, in a venv
# of its own:
#
#     bash benchmarks/interop/robomimic_check.sh [DEMOS.hdf5]
#
# Makes (or reuses) $ROBOMIMIC_VENV (default runs/robomimic-venv: robomimic 0.3.0, robosuite 1.5.2,
# mujoco 3.3.x, torch 2.13.0 CPU, torchvision 0.28.0; ~2 GB), collects 12 Can demos with olaf (or
# takes the file given) and, with robomimic's own code:
#   1. rebuilds the environment from the file: EnvUtils.create_env_from_metadata(
#      env_meta=FileUtils.get_env_metadata_from_dataset(path)), restores demo_0's first 10
#      simulator states and steps each with its recorded action, comparing with the recorded obs;
#   2. loads SequenceDataset(..., filter_by_attribute="train") and checks it holds mask/train's demos;
#   3. runs robomimic's scripts/split_train_val.py split (--ratio 0.1, seed 0) on a copy and checks
#      it equals the mask/train and mask/valid olaf wrote.
#
# What this script patches in that venv, because robomimic 0.3.0 cannot import beside these
# releases otherwise (nothing in olaf depends on it):
#   - a stub `mujoco_py` package: robomimic/envs/env_robosuite.py does `import mujoco_py` (robosuite
#     before 1.5 ran on mujoco-py; 1.5 uses the `mujoco` bindings, and mujoco-py does not build
#     here). robomimic uses only `mujoco_py.builder.MujocoException`, in the stub an Exception.
#   - a stub `torchvision._meta_registrations`: PyPI's torchvision 0.28.0 is a CUDA build whose C++
#     ops do not load beside the CPU torch 2.13.0, and that module registers meta kernels for them
#     at import (`operator torchvision::nms does not exist`); robomimic's low-dim code never calls
#     those ops.
#   - `six`, which robomimic/config/base_config.py imports without declaring it.
set -euo pipefail
cd "$(dirname "$0")/../.."
OLAF=.venv/bin
VENV=${ROBOMIMIC_VENV:-runs/robomimic-venv}
WORK=${ROBOMIMIC_CHECK_DIR:-runs/robomimic_check}
mkdir -p "$WORK"

if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import robomimic, robosuite" 2>/dev/null; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet "robomimic==0.3.0" "robosuite==1.5.2" "mujoco>=3.3,<3.4" "torch==2.13.0" \
    "torchvision==0.28.0" six
fi
SITE=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
if [ ! -f "$SITE/mujoco_py/__init__.py" ]; then
  mkdir -p "$SITE/mujoco_py"
  cat > "$SITE/mujoco_py/__init__.py" <<'EOF'
"""Stub written by olaf's benchmarks/interop/robomimic_check.sh: robomimic 0.3.0 imports mujoco_py
but, on robosuite 1.5, uses only mujoco_py.builder.MujocoException."""
from . import builder  # noqa: F401
EOF
  printf 'class MujocoException(Exception):\n    """Stub (see mujoco_py/__init__.py)."""\n' > "$SITE/mujoco_py/builder.py"
  echo "patched: $SITE/mujoco_py (a stub package: builder.MujocoException)"
else
  echo "patched (by an earlier run): $SITE/mujoco_py (a stub package: builder.MujocoException)"
fi
TV="$SITE/torchvision/_meta_registrations.py"
if [ -f "$TV" ] && ! grep -q "Stub written by olaf" "$TV"; then
  cp "$TV" "$TV.orig"
  echo '"""Stub written by olaf'"'"'s benchmarks/interop/robomimic_check.sh (the original: _meta_registrations.py.orig)."""' > "$TV"
  echo "patched: $TV (emptied; the original kept as $TV.orig)"
elif [ -f "$TV.orig" ]; then
  echo "patched (by an earlier run): $TV (emptied; the original kept as $TV.orig)"
fi
"$VENV/bin/python" -c "import robomimic, robosuite, mujoco, torch, torchvision; print('robomimic', robomimic.__version__, \
'robosuite', robosuite.__version__, 'mujoco', mujoco.__version__, 'torch', torch.__version__, 'torchvision', \
torchvision.__version__)" 2>&1 | grep -v -i "warn" | tail -1

DEMOS=${1:-}
if [ -z "$DEMOS" ]; then
  DEMOS=$WORK/demos.hdf5
  [ -f "$DEMOS" ] || $OLAF/olaf collect-demos --task can --n 12 --out "$DEMOS" --overwrite
fi
$OLAF/olaf validate "$DEMOS"

MUJOCO_GL=${MUJOCO_GL:-egl} "$VENV/bin/python" - "$DEMOS" "$WORK" <<'EOF'
import json
import shutil
import sys
import warnings
from pathlib import Path

import h5py
import numpy as np

warnings.filterwarnings("ignore")
import robomimic.utils.env_utils as EnvUtils  # noqa: E402
import robomimic.utils.file_utils as FileUtils  # noqa: E402
import robomimic.utils.obs_utils as ObsUtils  # noqa: E402
from robomimic.scripts.split_train_val import split_train_val_from_hdf5  # noqa: E402
from robomimic.utils.dataset import SequenceDataset  # noqa: E402

path, work = sys.argv[1], Path(sys.argv[2])
LOW_DIM = ["object", "robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos"]

# 1. the environment, rebuilt from the file's metadata alone
env_meta = FileUtils.get_env_metadata_from_dataset(path)
print("env_meta keys:", sorted(env_meta), "type", env_meta["type"], "env_name", env_meta["env_name"])
ObsUtils.initialize_obs_modality_mapping_from_dict({"low_dim": LOW_DIM})  # as robomimic's playback script
env = EnvUtils.create_env_from_metadata(env_meta=env_meta)
print("robomimic env:", type(env).__name__, env.name, "robosuite", env.version)
with h5py.File(path) as f:
    demo = f["data/demo_0"]
    states, actions = demo["states"][()], demo["actions"][()]
    recorded = {k: demo["next_obs"][k][()] for k in LOW_DIM}
env.reset()
steps, worst = 10, {}
for t in range(steps):  # from each recorded state, the recorded action: one step each
    env.reset_to({"states": states[t]})
    obs, reward, done, info = env.step(actions[t])
    for k in LOW_DIM:
        worst[k] = max(worst.get(k, 0.0), float(np.abs(obs[k] - recorded[k][t]).max()))
print(f"stepped demo_0's first {steps} actions, each from its recorded state; max |robomimic obs - olaf's "
      "next_obs|: " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
# a few mm, growing with t: a state restores the simulator, not the OSC controller's goal, which
# carries over from the step before; olaf's own env restored the same way misses by the same kind of
# amount (0.3-2.1 mm over the first 5 steps of such a demo, measured 2026-12-18)
assert worst["robot0_eef_pos"] < 1e-2, "the rebuilt environment does not step like the one that recorded"

# 2. robomimic's SequenceDataset on the train filter key
with h5py.File(path) as f:
    train = sorted(e.decode() for e in f["mask/train"][()])
    valid = sorted(e.decode() for e in f["mask/valid"][()])
    lengths = {name: int(f["data"][name].attrs["num_samples"]) for name in f["data"]}
ds = SequenceDataset(hdf5_path=path, obs_keys=LOW_DIM, dataset_keys=("actions", "rewards", "dones"),
                     frame_stack=1, seq_length=10, pad_frame_stack=True, pad_seq_length=True, get_pad_mask=False,
                     goal_mode=None, hdf5_cache_mode="low_dim", hdf5_use_swmr=True, hdf5_normalize_obs=False,
                     filter_by_attribute="train", load_next_obs=False)
item = ds[0]
assert sorted(ds.demos) == train and len(ds) == sum(lengths[n] for n in train)
print(f"SequenceDataset(filter_by_attribute='train'): {len(ds.demos)} demos (mask/valid: {len(valid)}), "
      f"{len(ds)} samples; item actions {tuple(item['actions'].shape)}, obs/object {tuple(item['obs']['object'].shape)}")

# 3. robomimic's own split of the same file
copy = work / "split_copy.hdf5"
shutil.copy(path, copy)
with h5py.File(copy, "a") as f:
    del f["mask"]
np.random.seed(0)  # what split_train_val.py's __main__ does
split_train_val_from_hdf5(str(copy), val_ratio=0.1)
with h5py.File(copy) as f:
    theirs = (sorted(e.decode() for e in f["mask/train"][()]), sorted(e.decode() for e in f["mask/valid"][()]))
assert theirs == (train, valid), f"robomimic's split {theirs} differs from olaf's {(train, valid)}"
print(f"robomimic's split_train_val (ratio 0.1, seed 0) gives the same mask/train and mask/valid: valid = {valid}")
print("OK: robomimic 0.3.0 rebuilds the env, steps it, and loads the train split")
EOF
