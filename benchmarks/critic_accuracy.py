"""Critic accuracy against the oracle on simulated-user stops, for long and short feedback.

    .venv/bin/python benchmarks/critic_accuracy.py --tasks can square threading coffee --n 160 \
        --critics keyword embedded [openai]

For each task: reuse (or make) the calibrated pretrained policy (runs/pretrained/<task>/seed0),
collect ``n`` verbal-only interaction episodes with long and with short feedback (seed 1, so they
differ from interaction_stats' data), and score each critic's choice at every stop against the
oracle's (the simulated user's privileged intent resolved in the same scene): the same unit move
and the same gripper value. Also scores the critics with the correction removed (no feedback),
and the embedded reader on the hand-written held-out corrections in tests/critic. Prints markdown
tables; answers are not cached, so seconds are real.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from olaf.critic.accuracy import evaluate_critic, load_queries, markdown
from olaf.interact import InteractConfig, interact
from olaf.pretrain import pretrain

HELDOUT = Path(__file__).resolve().parents[1] / "tests" / "critic" / "heldout_corrections.json"


def heldout(readers: list[str]) -> None:
    import numpy as np

    from olaf.critic.grounded import KeywordReader
    from olaf.critic.scene import Scene

    rows = json.loads(HELDOUT.read_text())
    scene = Scene(robot_pos=np.zeros(3), robot_yaw=0.0)
    print(f"\n### Hand-written held-out corrections ({len(rows)})\n")
    print("| reader | gripper | motion | both | s / correction |")
    print("|---|---|---|---|---|")
    for name in readers:
        if name == "embedded":
            from olaf.critic.embedded import EmbeddedReader, LanguageModel

            LanguageModel.get()
            reader = EmbeddedReader()
        elif name == "keyword":
            reader = KeywordReader()
        else:
            continue
        start = time.perf_counter()
        results = [(reader.read(text, scene)[0], grip, motion) for text, grip, motion in rows]
        seconds = (time.perf_counter() - start) / len(rows)
        g = np.mean([i.gripper == grip for i, grip, _ in results])
        m = np.mean([i.motion == motion for i, _, motion in results])
        b = np.mean([i.gripper == grip and i.motion == motion for i, grip, motion in results])
        print(f"| {name} | {g:.0%} | {m:.0%} | {b:.0%} | {seconds:.3f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tasks", nargs="+", default=["can", "square", "threading", "coffee"])
    parser.add_argument("--critics", nargs="+", default=["keyword", "embedded"])
    parser.add_argument("--n", type=int, default=160)
    parser.add_argument("--root", default="runs/pretrained")
    parser.add_argument("--out", default="runs/critic_bench")
    args = parser.parse_args()
    summary = []
    for task in args.tasks:
        folder = Path(args.root) / task / "seed0"
        if not (folder / "policy" / "last.pt").exists():
            pretrain(task, folder, seed=0, eval_n=30, workers=2, overwrite=True, progress=False)
        paths = []
        for kind in ("long", "short"):
            path = Path(args.out) / task / f"interactions_{kind}.hdf5"
            if not path.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
                interact(InteractConfig(task=task, policy=str(folder / "policy"), feedback=kind, n=args.n, seed=1),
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
    heldout(args.critics)
    out = Path(args.out) / "report.json"
    out.write_text(json.dumps({t: [r.to_dict() for r in rs] for t, rs in summary}, indent=1))
    print(f"\nfull report: {out}")


if __name__ == "__main__":
    main()
