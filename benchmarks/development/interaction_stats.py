"""Interaction statistics for each task's calibrated pretrained policy with the simulated user.

    .venv/bin/python benchmarks/development/interaction_stats.py --tasks can square threading coffee [--n 100]

For each task: make (or reuse) the pretrained policy with the task's defaults
(runs/pretrained/<task>/seed0), run ``n`` interaction episodes with long and with short feedback
(verbal only: an episode ends at its first stop), and print how many episodes were stopped, the
mix of mistake types and 10 sample corrections of each kind.
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

from olaf.data.hdf5 import iter_episodes
from olaf.interact import InteractConfig, interact
from olaf.pretrain import pretrain


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tasks", nargs="+", default=["can", "square", "threading", "coffee"])
    parser.add_argument("--n", type=int, default=100)
    parser.add_argument("--root", default="runs/pretrained")
    args = parser.parse_args()
    for task in args.tasks:
        folder = Path(args.root) / task / "seed0"
        if not (folder / "policy" / "last.pt").exists():
            pretrain(task, folder, seed=0, eval_n=30, workers=2, overwrite=True, progress=False)
        print(f"\n### {task}\n")
        print("| feedback | episodes | stopped | succeeded | mistake mix | seconds |")
        print("|---|---|---|---|---|---|")
        samples = {}
        for kind in ("long", "short"):
            out = folder / f"interactions_{kind}.hdf5"
            summary = interact(InteractConfig(task=task, policy=str(folder / "policy"), feedback=kind, n=args.n),
                               out, overwrite=True, progress=False)
            stopped = sum(1 for _, e in iter_episodes(out) if e.attrs["stops"])
            mix = ", ".join(f"{m} {c}" for m, c in summary.mistakes.most_common())
            print(f"| {kind} | {summary.episodes} | {stopped} | {summary.successes} | {mix} | "
                  f"{summary.seconds:.0f} |", flush=True)
            picked, seen = [], collections.Counter()
            for mistake, text in summary.samples:  # spread the samples over mistake types
                if seen[mistake] < 3 and len(picked) < 10:
                    picked.append((mistake, text))
                    seen[mistake] += 1
            for mistake, text in summary.samples:
                if len(picked) >= 10:
                    break
                if (mistake, text) not in picked:
                    picked.append((mistake, text))
            samples[kind] = picked
        for kind, picked in samples.items():
            print(f"\n{kind} corrections ({task}):\n")
            for mistake, text in picked:
                print(f"- [{mistake}] {text}")


if __name__ == "__main__":
    main()
