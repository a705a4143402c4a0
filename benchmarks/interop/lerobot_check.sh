#!/usr/bin/env bash
# Checks olaf's LeRobotDataset v3.0 export and import against the real lerobot (0.4.4), in its own
# venv (lerobot pins torch < 2.11; olaf pins torch 2.13.0, so they cannot share one).
#
#     bash benchmarks/interop/lerobot_check.sh [INTERACTIONS.hdf5]
#
# Makes (or reuses) $LEROBOT_VENV (default .lerobot-venv: lerobot 0.4.4 with torch 2.9.1, ~8 GB,
# ~10 minutes to install here), exports two olaf datasets -- an interaction dataset with its labels
# and corrections (the one given, else a tiny one made here), and 3 Can demos with cameras as AV1
# video -- and loads each with lerobot.datasets.lerobot_dataset.LeRobotDataset(repo_id, root=...):
# iterates every frame, checks the labels and indices, decodes camera frames and compares them with
# the olaf dataset's images. Then the other way: lerobot's own LeRobotDataset.create + add_frame +
# save_episode + finalize write a dataset (state, a camera as AV1 video, two tasks, lerobot's
# complementary_info.is_intervention flag), and olaf imports it, validates it and trains on it with
# default settings (no --set: it trains on the observations the file has).
set -euo pipefail
cd "$(dirname "$0")/../.."
OLAF=.venv/bin
VENV=${LEROBOT_VENV:-.lerobot-venv}
WORK=${LEROBOT_CHECK_DIR:-runs/lerobot_check}
mkdir -p "$WORK"

if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import lerobot" 2>/dev/null; then
  python3 -m venv "$VENV"
  # torchcodec 0.9 is the one built against torch 2.9 (0.10 fails to load beside it); it also needs
  # the system's FFmpeg libraries (apt-get install ffmpeg), else lerobot's pyav backend is used
  "$VENV/bin/pip" install --quiet "lerobot==0.4.4" "torch==2.9.1" "torchvision==0.24.1" "torchcodec>=0.9,<0.10"
fi
"$VENV/bin/python" -c "import lerobot, torch; print('lerobot', lerobot.__version__, 'torch', torch.__version__)" \
  2>/dev/null || "$VENV/bin/pip" show lerobot | head -2

INTERACTIONS=${1:-}
if [ -z "$INTERACTIONS" ]; then
  INTERACTIONS=$WORK/interactions.hdf5
  if [ ! -f "$INTERACTIONS" ]; then
    $OLAF/olaf collect-demos --task can --n 4 --out "$WORK/demos.hdf5" --overwrite
    $OLAF/olaf train --data "$WORK/demos.hdf5" --out "$WORK/policy" --epochs 1 --steps-per-epoch 20 --eval-every 0 --overwrite
    $OLAF/olaf interact --task can --policy "$WORK/policy" --n 6 --out "$INTERACTIONS" --overwrite
  fi
fi
[ -f "$WORK/cams.hdf5" ] || $OLAF/olaf collect-demos --task can --n 3 --cameras --out "$WORK/cams.hdf5" --overwrite

$OLAF/olaf export "$INTERACTIONS" "$WORK/lr_interactions" --overwrite
$OLAF/olaf export "$WORK/cams.hdf5" "$WORK/lr_cams" --overwrite
# what the olaf side says the frames are, for the lerobot side to compare with
$OLAF/python - "$INTERACTIONS" "$WORK/cams.hdf5" "$WORK/expected.npz" <<'EOF'
import sys
import numpy as np
from olaf.data.hdf5 import iter_episodes
labels = np.concatenate([e.extras.get("intv_labels", e.action_modes) for _, e in iter_episodes(sys.argv[1])])
actions = np.concatenate([e.actions for _, e in iter_episodes(sys.argv[1])]).astype(np.float32)
acted = np.concatenate([e.action_modes == 1 for _, e in iter_episodes(sys.argv[1])])
states = np.concatenate([e.states for _, e in iter_episodes(sys.argv[1])])
cams = [e for _, e in iter_episodes(sys.argv[2])]
np.savez(sys.argv[3], labels=labels, actions=actions, acted=acted, states=states,
         first=cams[0].obs["agentview_image"][0],
         second_ep_frame=cams[1].obs["agentview_image"][5])
EOF

"$VENV/bin/python" - "$WORK" <<'EOF'
import sys, time
from pathlib import Path
import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

work = Path(sys.argv[1])
expected = np.load(work / "expected.npz")
start = time.time()
ds = LeRobotDataset("olaf/interactions", root=work / "lr_interactions")
print(ds)
labels, actions, index, acted, states = [], [], [], [], []
for i in range(len(ds)):
    item = ds[i]
    labels.append(int(item["intv_label"]))
    actions.append(item["action"].numpy())
    index.append(int(item["index"]))
    acted.append(bool(item["complementary_info.is_intervention"]))
    states.append(item["sim_state"].numpy())
assert index == list(range(ds.num_frames)), "frame indices are not 0..N-1"
assert np.array_equal(np.array(labels), expected["labels"]), "intv_label differs from the olaf labels"
assert np.array_equal(np.stack(actions), expected["actions"]), "actions differ"
assert np.array_equal(np.array(acted), expected["acted"]), "complementary_info.is_intervention differs"
states = np.stack(states)
# float64 in the Parquet file; lerobot's item is a float32 tensor (its hf_transform_to_torch)
assert np.array_equal(states, expected["states"].astype(np.float32)), "sim_state differs"
print(f"interactions: {ds.num_episodes} episodes, {ds.num_frames} frames iterated, labels, actions and "
      f"complementary_info.is_intervention equal to olaf's ({sum(acted)} intervention frames), sim_state comes "
      f"back as {states.dtype} (max |lerobot - olaf float64| {np.abs(states - expected['states']).max():.1e}), "
      f"task: {ds.meta.tasks.index[0][:60]}... ({time.time() - start:.1f} s)")
print("stats keys:", sorted(ds.meta.stats["action"]))

key = "observation.images.agentview"
for backend in ("pyav", "torchcodec"):
    start = time.time()
    try:
        cams = LeRobotDataset("olaf/cams", root=work / "lr_cams", video_backend=backend)
        for i in range(len(cams)):
            item = cams[i]
    except Exception as exc:  # torchcodec without the system's FFmpeg libraries
        print(f"cameras, {backend} backend: could not decode: {str(exc).splitlines()[0][:120]}")
        continue
    print(f"cameras, {backend} backend: {cams.num_frames} frames decoded ({time.time() - start:.1f} s)")
cams = LeRobotDataset("olaf/cams", root=work / "lr_cams", video_backend="pyav")
first = (cams[0][key].permute(1, 2, 0).numpy() * 255).round()
ep1 = cams.meta.episodes[1]["dataset_from_index"]
second = (cams[ep1 + 5][key].permute(1, 2, 0).numpy() * 255).round()
err0 = float(np.abs(first - expected["first"]).mean())
err1 = float(np.abs(second - expected["second_ep_frame"]).mean())
print(f"cameras: {cams.num_episodes} episodes, {cams.num_frames} frames iterated with their video frames "
      f"decoded ({cams.meta.features[key]['info']['video.codec']}); mean |decoded - olaf| per pixel: "
      f"{err0:.1f} (episode 0, frame 0), {err1:.1f} (episode 1, frame 5) of 255 (lossy AV1, crf 30)")
assert err0 < 20 and err1 < 20, "decoded frames do not match the olaf images"
print("OK: lerobot 0.4.4 loads both folders")
EOF

# the other way: a dataset lerobot itself makes, imported and trained on by olaf
"$VENV/bin/python" - "$WORK/lr_made" <<'EOF'
import shutil
import sys
from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

root = Path(sys.argv[1])
shutil.rmtree(root, ignore_errors=True)
features = {"observation.state": {"dtype": "float32", "shape": (6,), "names": None},
            "observation.images.front": {"dtype": "video", "shape": (32, 32, 3),
                                         "names": ["height", "width", "channels"]},
            "action": {"dtype": "float32", "shape": (7,), "names": None},
            # as lerobot's HIL-SERL replay buffer writes it (rl/buffer.py: float32)
            "complementary_info.is_intervention": {"dtype": "float32", "shape": (1,), "names": None}}
ds = LeRobotDataset.create("local/made", fps=10, features=features, root=root, robot_type="simulated",
                           use_videos=True)
rng = np.random.default_rng(0)
yy, xx = np.mgrid[0:32, 0:32]
for episode, task in enumerate(["pick up the cube", "push the cube left"]):
    for t in range(20):
        image = np.stack([(xx * 8 + 5 * t) % 256, (yy * 8 + 3 * t) % 256, np.full_like(xx, 40 * episode)], -1)
        ds.add_frame({"observation.state": rng.normal(size=6).astype(np.float32),
                      "observation.images.front": image.astype(np.uint8),
                      "action": rng.uniform(-1, 1, size=7).astype(np.float32),
                      "complementary_info.is_intervention": np.array([float(t >= 15)], dtype=np.float32),
                      "task": task})
    ds.save_episode()
ds.finalize()
print(f"lerobot made {root}: {ds.num_episodes} episodes, {ds.num_frames} frames, fps {ds.fps}, "
      f"tasks {list(ds.meta.tasks.index)}, video {ds.meta.features['observation.images.front']['info']['video.codec']}")
EOF
$OLAF/olaf import-lerobot "$WORK/lr_made" "$WORK/made.hdf5" --overwrite
$OLAF/olaf validate "$WORK/made.hdf5"
$OLAF/python - "$WORK/made.hdf5" <<'EOF'
import sys

import h5py

from olaf.data.hdf5 import decode_attr, iter_episodes

import numpy as np

with h5py.File(sys.argv[1]) as f:
    attrs = {k: decode_attr(f["data"].attrs[k]) for k in ("fps", "lerobot_tasks", "olaf_obs_keys")}
episodes = [e for _, e in iter_episodes(sys.argv[1])]
tasks = [e.attrs["tasks"] for e in episodes]
acted = [int((e.action_modes == 1).sum()) for e in episodes]
yy, xx = np.mgrid[0:32, 0:32]  # the pictures lerobot was given, as made above
errors = [float(np.abs(e.obs["front_image"][t].astype(float) - np.stack(
    [(xx * 8 + 5 * t) % 256, (yy * 8 + 3 * t) % 256, np.full_like(xx, 40 * i)], -1)).mean())
    for i, e in enumerate(episodes) for t in range(20)]
print(f"imported: {attrs}; per episode tasks {tasks}; front_image {episodes[0].obs['front_image'].shape}, "
      f"mean |decoded - given| per pixel at most {max(errors):.1f} of 255; intervention steps per episode {acted}")
assert attrs["fps"] == 10 and tasks == [["pick up the cube"], ["push the cube left"]] and acted == [5, 5]
assert episodes[0].obs["front_image"].shape == (20, 32, 32, 3) and max(errors) < 20
EOF
$OLAF/olaf train --data "$WORK/made.hdf5" --out "$WORK/made_policy" --epochs 1 --steps-per-epoch 5 --overwrite
echo "OK: olaf imports, validates and trains (default settings) on a dataset lerobot 0.4.4 made"
