"""Critic accuracy against the oracle on simulated-user stops, for long and short feedback.

    .venv/bin/python benchmarks/reader/critic_accuracy.py --tasks can square threading coffee --n 160 \
        --critics keyword embedded [openai]

For each task: reuse (or make) the calibrated pretrained policy (runs/pretrained/<task>/seed0),
collect ``n`` verbal-only interaction episodes with long and with short feedback (seed 1, so they
differ from interaction_stats' data), and score each critic's choice at every stop against the
oracle's (the simulated user's privileged intent resolved in the same scene): the same unit move
and the same gripper value. Also scores the critics with the correction removed (no feedback),
and the readers on the hand-written held-out corrections in tests/critic (v2 and v1). Prints markdown
tables; answers are not cached, so seconds are real.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np

from olaf.critic.accuracy import evaluate_critic, load_queries, markdown
from olaf.critic.scene import Scene
from olaf.interact import InteractConfig, interact
from olaf.pretrain import pretrain

HELDOUT = Path(__file__).resolve().parents[2] / "tests" / "critic"
EMPTY_SCENE = Scene(robot_pos=np.zeros(3), robot_yaw=0.0)


def heldout(readers: list[str], heads: list[Path] | None = None) -> None:
    """The readers on the 2026-12-17 development sets (``[text, gripper, motion]``), each sentence
    read at an empty scene (no object names: a "toward" can come only from the model's heads)."""
    from olaf.critic.embedded import HEADS_PATH, EmbeddedReader, HeadsReader
    from olaf.critic.readers import make_reader

    sets = {name: json.loads((HELDOUT / f"{name}.json").read_text())
            for name in ("heldout_v3", "heldout_v2", "heldout_v1")}
    print("\n### The 2026-12-17 development sets (v3, v2: written apart from corpus and phrase book, v3 "
          "weighted to the gripper; v1: the first set, not apart)\n")
    print("| set | reader | gripper | motion | both | read by the heads | s / correction |")
    print("|---|---|---|---|---|---|---|")
    variants = [(name, path) for name in readers
                for path in ((heads or [HEADS_PATH]) if name in ("embedded", "heads") else [None])]
    for (set_name, rows), (name, path) in itertools.product(sets.items(), variants):
        if path is not None:
            reader = (EmbeddedReader if name == "embedded" else HeadsReader)(path)
            label = f"{name} ({path.name})" if heads else name
        else:
            reader, label = make_reader(name), name
        reader.read("warm up", EMPTY_SCENE)  # a model's load apart from the timing
        start = time.perf_counter()
        right = heldout_right(reader, rows, EMPTY_SCENE)
        seconds = (time.perf_counter() - start) / len(rows)
        g, m, b = (right[field].mean() for field in ("gripper", "motion", "both"))
        print(f"| {set_name} ({len(rows)}) | {label} | {g:.1%} | {m:.1%} | {b:.1%} | {right['heads']} | "
              f"{seconds:.3f} |")


def heldout_right(reader, rows: list, scene) -> dict:
    """Per development sentence ``(text, gripper, motion)``, whether ``reader`` got the gripper, the
    motion and both right (boolean arrays, in the rows' order), and how many the heads read."""
    import numpy as np

    from olaf.critic.sets import read_set

    scored, _ = read_set(reader, [{"text": t, "task": "-", "gripper": g, "motion": m, "target": None}
                                  for t, g, m in rows], {"-": scene})
    gripper = np.array([r["gripper_ok"] for r in scored])
    motion = np.array([r["motion_ok"] for r in scored])
    return {"gripper": gripper, "motion": motion, "both": gripper & motion,
            "heads": sum(r["read_by"] == "heads" for r in scored)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tasks", nargs="+", default=["can", "square", "threading", "coffee"])
    parser.add_argument("--critics", nargs="+", default=["keyword", "embedded"])
    parser.add_argument("--n", type=int, default=160)
    parser.add_argument("--root", default="runs/pretrained")
    parser.add_argument("--out", default="runs/critic_bench")
    parser.add_argument("--heldout-only", action="store_true",
                        help="only the 2026-12-17 development sets (tests/critic/heldout_v1..v3.json)")
    parser.add_argument("--heads", nargs="+", type=Path, help="embedded heads files to compare (default: shipped)")
    parser.add_argument("--vague-rate", type=float, default=0.0, help="simulated user: share of vague corrections")
    parser.add_argument("--wrong-rate", type=float, default=0.0,
                        help="simulated user: share of corrections that name the opposite direction")
    args = parser.parse_args()
    summary = []
    if args.heldout_only:
        return heldout(args.critics, args.heads)
    for task in args.tasks:
        folder = Path(args.root) / task / "seed0"
        if not (folder / "policy" / "last.pt").exists():
            pretrain(task, folder, seed=0, eval_n=30, workers=2, overwrite=True, progress=False)
        paths = []
        for kind in ("long", "short"):
            user = "" if not (args.vague_rate or args.wrong_rate) else f"_v{args.vague_rate:g}_w{args.wrong_rate:g}"
            path = Path(args.out) / task / f"interactions_{kind}{user}.hdf5"
            if not path.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
                interact(InteractConfig(task=task, policy=str(folder / "policy"), feedback=kind, n=args.n, seed=1,
                                        vague_rate=args.vague_rate, wrong_rate=args.wrong_rate),
                         path, overwrite=True, progress=False)
            paths.append(path)
        queries = load_queries(paths)
        reports = [evaluate_critic("oracle", queries, no_feedback=False, progress=False)]
        reports += [evaluate_critic(name, queries, progress=False) for name in args.critics]
        reports += [evaluate_critic(name, queries, progress=False, no_feedback=True) for name in args.critics[:1]]
        print(f"\n### {task} ({len(queries)} stops)\n")
        print(markdown(reports).split("\n\n")[0])
        for report in reports:
            if report.load_seconds:
                print(f"\n{report.critic}: model load {report.load_seconds:.1f} s (once per process)")
        summary.append((task, reports))
    heldout(args.critics, args.heads)
    user = "" if not (args.vague_rate or args.wrong_rate) else f"_v{args.vague_rate:g}_w{args.wrong_rate:g}"
    out = Path(args.out) / f"report{user}.json"
    out.write_text(json.dumps({t: [r.to_dict() for r in rs] for t, rs in summary}, indent=1))
    print(f"\nfull report: {out}")


if __name__ == "__main__":
    main()
