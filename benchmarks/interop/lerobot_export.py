"""Memory and time of `olaf export --format lerobot` as the dataset grows.

    .venv/bin/python benchmarks/interop/lerobot_export.py [--lowdim 100 1000] [--images 10 100] [--steps 150]

Writes synthetic olaf datasets shaped like Can's (low-dim obs 23 values, 71-value simulator states,
a correction per episode; with --images two 84x84 cameras whose frames are smooth moving gradients,
so the AV1 encoder sees camera-like content, not noise), then exports each in a fresh process and
reports its peak RSS (ru_maxrss) and seconds per episode, side by side for the sizes given. Streaming
means the peak does not grow with the number of episodes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from olaf.data.episode import Episode
from olaf.data.hdf5 import DatasetWriter

ENV_ARGS = {"env_name": "PickPlaceCan", "env_type": 1, "env_kwargs": {}, "olaf": {"task": "can", "config": {}}}


def episode(steps: int, seed: int, images: bool) -> Episode:
    rng = np.random.default_rng(seed)
    obs = {"object": rng.normal(size=(steps + 1, 14)), "robot0_eef_pos": rng.normal(size=(steps + 1, 3)),
           "robot0_eef_quat": rng.normal(size=(steps + 1, 4)), "robot0_gripper_qpos": rng.normal(size=(steps + 1, 2))}
    if images:
        y, x = np.mgrid[0:84, 0:84]
        for cam, phase in (("agentview_image", 0.0), ("robot0_eye_in_hand_image", 1.0)):
            t = np.arange(steps + 1)[:, None, None]
            base = (np.sin((x[None] + t + phase * 20) / 9.0) + np.cos((y[None] - t) / 13.0)) * 60 + 128
            obs[cam] = np.stack([base, base * 0.8, 255 - base], axis=-1).clip(0, 255).astype(np.uint8)
    labels = np.zeros(steps, dtype=np.int64)
    labels[steps - 20:steps - 5] = -10
    return Episode(obs={k: v[:-1] for k, v in obs.items()}, next_obs={k: v[1:] for k, v in obs.items()},
                   actions=rng.uniform(-1, 1, size=(steps, 7)), rewards=np.zeros(steps),
                   dones=np.r_[np.zeros(steps - 1), 1].astype(np.int64), states=rng.normal(size=(steps, 71)),
                   action_modes=np.zeros(steps, dtype=np.int8), attrs={"seed": seed, "success": False},
                   extras={"intv_labels": labels},
                   tables={"corrections": {"step": np.array([steps - 5]),
                                           "text": np.array(["Move to your left to get above the can."], dtype=object),
                                           "kind": np.array(["long"], dtype=object)}})


def make(path: Path, n: int, steps: int, images: bool) -> None:
    with DatasetWriter(path, ENV_ARGS) as writer:
        for i in range(n):
            writer.add(episode(steps, i, images))


CHILD = """
import json, resource, sys, time
from olaf.data.lerobot import export_lerobot
start = time.perf_counter()
report = export_lerobot(sys.argv[1], sys.argv[2], "Pick the can and place it in the other bin.", videos=True)
print(json.dumps({"seconds": time.perf_counter() - start, "episodes": report.episodes, "frames": report.frames,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def measure(src: Path, out: Path) -> dict:
    result = subprocess.run([sys.executable, "-c", CHILD, str(src), str(out)], capture_output=True, text=True,
                            check=True)
    return json.loads(result.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--lowdim", type=int, nargs="*", default=[100, 1000])
    parser.add_argument("--images", type=int, nargs="*", default=[10, 100])
    parser.add_argument("--steps", type=int, default=150)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind, sizes in (("low-dim", args.lowdim), ("2 cameras 84x84, AV1", args.images)):
            for n in sizes:
                src = Path(tmp) / f"{kind[:3]}_{n}.hdf5"
                make(src, n, args.steps, images=kind != "low-dim")
                r = measure(src, Path(tmp) / f"out_{kind[:3]}_{n}")
                size = sum(p.stat().st_size for p in (Path(tmp) / f"out_{kind[:3]}_{n}").rglob("*") if p.is_file())
                rows.append((kind, n, r, size / 2 ** 20))
                print(f"{kind}: {n} episodes done", file=sys.stderr)
    print(f"\n{args.steps} steps per episode; one export per row, each in a fresh process\n")
    print("| dataset | episodes | frames | peak RSS (MB) | s / episode | output (MB) |")
    print("|---|---|---|---|---|---|")
    for kind, n, r, size in rows:
        print(f"| {kind} | {n} | {r['frames']} | {r['peak_rss_mb']:.0f} | {r['seconds'] / n:.3f} | {size:.1f} |")


if __name__ == "__main__":
    main()
