"""Why OLAF's gain was small: what the relabeled data looks like, from an experiment's folders.

For each task and seed of one or more experiment folders (``olaf experiment ... --out DIR``) it reads
the demos, the interaction datasets and every relabeled dataset beside them, and prints:

1. mean |action| per dimension of the demos, of the robot's own steps, and of the K-step windows
   before the stops (the paper sets its unit move "around the average value of robot actions");
2. per relabeled dataset, the share of relabeled steps whose component on the axis the relabel
   moved along still has the other sign (it still moves the way the correction said not to), and
   the same against the user's meaning (the simulated user's privileged intent), plus the share of
   relabeled gripper values that contradict the intent's gripper;
3. where the K window falls in each mistake: the simulated user's delay from the detected onset to
   the stop, and the mistake's steps left before the window (imitated as they were) or inside it.

It only reads; nothing is trained or rolled out. Usage:

    .venv/bin/python benchmarks/development/mechanism.py runs/exp/dev_can [more experiment folders]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from olaf.critic.intent import AXIS_INDEX, ONEDIM_MOVES
from olaf.data.hdf5 import open_dataset
from olaf.data.interactions import IntvLabel, RelabelStatus

DIMS = ("x", "y", "z", "roll", "pitch", "yaw")
ROBOT, PRE = int(IntvLabel.ROBOT), int(IntvLabel.PRE_INTERVENTION)


def _episodes(path: Path):
    with open_dataset(path) as f:
        for name in f["data"]:
            yield f["data"][name]


def mean_abs(paths: list[Path], mode: str) -> np.ndarray:
    """Mean |action| per dimension (6) over the demos' steps, the robot's steps or the windows."""
    rows = []
    for path in paths:
        for ep in _episodes(path):
            actions = ep["actions"][()][:, :6]
            if mode == "demo":
                rows.append(actions)
                continue
            labels = ep["intv_labels"][()]
            rows.append(actions[labels == (ROBOT if mode == "robot" else PRE)])
    rows = [r for r in rows if len(r)]
    return np.abs(np.concatenate(rows)).mean(axis=0) if rows else np.full(6, np.nan)


def _share(a: int, b: int) -> float:
    return a / b if b else float("nan")


def wrong_sign(path: Path) -> dict[str, float]:
    """Shares of the relabeled steps that still move against the relabel's axis and sign, and
    against the intent's; gripper values against the intent's gripper."""
    n = wrong_chosen = wrong_meant = meant_n = grip_n = grip_wrong = 0
    before_chosen = 0
    for ep in _episodes(path):
        status = ep["relabel_status"][()]
        candidate = ep["relabel_candidate"][()]
        actions, original = ep["actions"][()], ep["relabel_original_actions"][()]
        corrections = ep["corrections"]
        stops = corrections["step"][()]
        intents = [json.loads(s) for s in corrections["intent"][()]]
        for i in np.flatnonzero(status == int(RelabelStatus.RELABELED)):
            n += 1
            if candidate[i] >= 0:
                axis, sign = ONEDIM_MOVES[candidate[i]]
                j = AXIS_INDEX[axis]
                wrong_chosen += int(actions[i, j] * sign <= 0)
                before_chosen += int(original[i, j] * sign <= 0)
            stop = int(np.searchsorted(stops, i, side="left"))  # the window's stop: the first at or after i
            intent = intents[min(stop, len(intents) - 1)]
            motion = intent.get("motion")
            if motion:
                meant_n += 1
                j = AXIS_INDEX[motion["axis"]]
                wrong_meant += int(actions[i, j] * motion["sign"] <= 0)
            if intent.get("gripper"):
                grip_n += 1
                want = 1.0 if intent["gripper"] == "close" else -1.0
                grip_wrong += int(actions[i, 6] * want <= 0)
    return {"steps": n, "orig_wrong_chosen": _share(before_chosen, n), "wrong_chosen": _share(wrong_chosen, n),
            "wrong_meant": _share(wrong_meant, meant_n), "grip_n": grip_n, "grip_wrong": _share(grip_wrong, grip_n)}


def gripper_stops(path: Path) -> Counter:
    """Per mistake whose intent names a gripper command: stops, and stops whose relabeled
    gripper (its first relabeled step) is against it."""
    counts: Counter = Counter()
    for ep in _episodes(path):
        status, actions = ep["relabel_status"][()], ep["actions"][()]
        corrections = ep["corrections"]
        relabeled = np.flatnonzero(status == int(RelabelStatus.RELABELED))
        previous = -1
        for stop, raw in zip(corrections["step"][()], corrections["intent"][()], strict=True):
            intent = json.loads(raw)
            steps = relabeled[(relabeled > previous) & (relabeled < stop)]
            previous = int(stop)
            if not intent.get("gripper") or not len(steps):
                continue
            want = 1.0 if intent["gripper"] == "close" else -1.0
            key = f"{intent['mistake']} ({intent['gripper']})"
            counts[(key, "stops")] += 1
            counts[(key, "wrong")] += int(actions[steps[0], 6] * want <= 0)
    return counts


def window_placement(path: Path, k: int) -> dict[str, float]:
    """Delay (onset -> stop) and the mistake's steps before / inside the K window, per stop."""
    delays = []
    for ep in _episodes(path):
        c = ep["corrections"]
        for onset, step in zip(c["onset"][()], c["step"][()], strict=True):
            if onset >= 0:
                delays.append(int(step - onset))
    d = np.array(delays)
    if not len(d):
        return {"stops": 0}
    return {"stops": len(d), "delay_mean": d.mean(), "delay_min": int(d.min()), "delay_max": int(d.max()),
            "before_window": np.maximum(d - k, 0).mean(), "inside_window": np.minimum(d, k).mean(),
            "window_before_onset": np.maximum(k - d, 0).mean()}


def intents(path: Path) -> tuple[dict[str, int], dict[str, int]]:
    """How often each mistake is detected, and each motion meant, over the stops."""
    mistakes: dict[str, int] = defaultdict(int)
    motions: dict[str, int] = defaultdict(int)
    for ep in _episodes(path):
        for raw in ep["corrections"]["intent"][()]:
            intent = json.loads(raw)
            mistakes[intent.get("mistake") or "?"] += 1
            motion = intent.get("motion")
            grip = f", {intent['gripper']}" if intent.get("gripper") else ""
            motions[(f"{'+' if motion['sign'] > 0 else '-'}{motion['axis']}" if motion else "none") + grip] += 1
    return mistakes, motions


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", nargs="+", type=Path)
    parser.add_argument("--k", default="15,30,45", help="windows to place in the mistakes (default 15,30,45)")
    args = parser.parse_args(argv)
    stats: dict[str, dict[str, list[np.ndarray]]] = defaultdict(lambda: defaultdict(list))
    relabels: dict[tuple[str, str], list[dict]] = defaultdict(list)
    grippers: dict[tuple[str, str], Counter] = defaultdict(Counter)
    windows: dict[tuple[str, str, int], list[dict]] = defaultdict(list)
    said: dict[str, list[dict[str, int]]] = defaultdict(lambda: [defaultdict(int), defaultdict(int)])
    ks = [int(k) for k in args.k.split(",")]
    for folder in args.folders:
        if not folder.is_dir():
            print(f"mechanism: {folder}: no such experiment folder", file=sys.stderr)
            return 2
        for seed_dir in sorted(folder.glob("*/seed*")):
            task = seed_dir.parent.name
            demos = seed_dir / "pretrain" / "demos.hdf5"
            if demos.exists():
                stats[task]["demos"].append(mean_abs([demos], "demo"))
            for data in sorted(seed_dir.glob("interact_*.hdf5")):
                kind = data.stem.split("__")[0]
                if "__relabel_" in data.stem:
                    name = data.stem.split("__relabel_")[1] + f" ({kind})"
                    relabels[(task, name)].append(wrong_sign(data))
                    grippers[(task, name)].update(gripper_stops(data))
                    continue
                stats[task][f"robot ({kind})"].append(mean_abs([data], "robot"))
                stats[task][f"windows ({kind})"].append(mean_abs([data], "windows"))
                for k in ks:
                    windows[(task, kind, k)].append(window_placement(data, k))
                if kind == "interact_long":
                    for total, counts in zip(said[task], intents(data), strict=True):
                        for key, n in counts.items():
                            total[key] += n
    print("## Mean |action| per dimension (mean over seeds)\n")
    print("| task | steps | " + " | ".join(DIMS) + " | mean x,y,z |")
    print("|---|---|" + "---|" * (len(DIMS) + 1))
    for task, rows in stats.items():
        for name, values in rows.items():
            m = np.nanmean(np.stack(values), axis=0)
            print(f"| {task} | {name} | " + " | ".join(f"{v:.3f}" for v in m) + f" | {m[:3].mean():.3f} |")
    print("\n## Relabeled steps that still move the wrong way (mean over seeds)\n")
    print("| task | relabeling | steps | originals against the chosen move | relabeled against the chosen "
          "move | relabeled against the user's meaning | gripper steps | gripper against the meaning |")
    print("|---|---|---|---|---|---|---|---|")
    for (task, name), rows in sorted(relabels.items()):
        mean = {key: float(np.nanmean([r[key] for r in rows])) for key in rows[0]}
        print(f"| {task} | {name} | {mean['steps']:.0f} | {mean['orig_wrong_chosen']:.1%} | {mean['wrong_chosen']:.1%} "
              f"| {mean['wrong_meant']:.1%} | {mean['grip_n']:.0f} | {mean['grip_wrong']:.1%} |")
    print("\n## Gripper relabels against the user's meaning, per mistake (stops, all seeds)\n")
    print("| task | relabeling | mistake (meant gripper) | stops | against the meaning |\n|---|---|---|---|---|")
    for (task, name), counts in sorted(grippers.items()):
        for key in sorted({k for k, _ in counts}):
            print(f"| {task} | {name} | {key} | {counts[(key, 'stops')]} | {counts[(key, 'wrong')]} |")
    print("\n## Where the K window falls (per stop, mean over seeds)\n")
    print("| task | data | K | stops | delay onset->stop (mean, min-max) | mistake steps before the window | "
          "inside it | window steps before the onset |")
    print("|---|---|---|---|---|---|---|---|")
    for (task, kind, k), rows in sorted(windows.items()):
        rows = [r for r in rows if r["stops"]]
        if not rows:
            continue
        mean = {key: float(np.mean([r[key] for r in rows])) for key in rows[0]}
        low, high = min(r["delay_min"] for r in rows), max(r["delay_max"] for r in rows)
        print(f"| {task} | {kind} | {k} | {mean['stops']:.0f} | {mean['delay_mean']:.1f} ({low}-{high}) "
              f"| {mean['before_window']:.1f} | {mean['inside_window']:.1f} | {mean['window_before_onset']:.1f} |")
    print("\n## What the simulated user meant at the stops (long feedback, all seeds)\n")
    for task, (mistakes, motions) in said.items():
        n = sum(mistakes.values())
        print(f"- {task}, {n} stops. Mistakes: " + ", ".join(f"{k} {v}" for k, v in sorted(
            mistakes.items(), key=lambda kv: -kv[1])) + ". Meant: " + ", ".join(
            f"{k} {v}" for k, v in sorted(motions.items(), key=lambda kv: -kv[1])) + ".")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
