"""How well each simulated intervener drives when it takes over: the expert (the reference's own
action) vs the keyboard operator (keys, a reaction time late, sometimes wrong).

Both run the same interaction episodes (same policy, same seeds, the same user up to who drives),
so the robot's first stop of each episode is the same; the success rates are paired by episode.

    .venv/bin/python benchmarks/table2/intervener.py --policy runs/exp/test3_teacher_can/can/seed19/pretrain/policy \
        --n 40
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from olaf.data.hdf5 import episode_names, open_dataset, read_episode
from olaf.interact import InteractConfig, interact
from olaf.stats import mcnemar_exact, wilson_interval


def run(policy: str, task: str, n: int, seed: int, intervener: str, out: Path) -> list[dict]:
    config = InteractConfig(task=task, policy=policy, n=n, intervene=True, seed=seed,
                            user_options={"reference": "teacher", "intervener": intervener})
    interact(config, out / f"{intervener}.hdf5", progress=False)
    rows = []
    with open_dataset(out / f"{intervener}.hdf5") as f:
        for name in episode_names(f):
            episode = read_episode(f["data"][name])
            driven = episode.action_modes == 1
            rows.append({"success": bool(episode.attrs["success"]), "intervention_steps": int(driven.sum()),
                         "steps": len(driven)})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", required=True)
    parser.add_argument("--task", default="can")
    parser.add_argument("--n", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for intervener in ("expert", "keyboard"):
            results[intervener] = run(args.policy, args.task, args.n, args.seed, intervener, Path(tmp))
    print(f"{args.task}, {args.n} interaction episodes (seed {args.seed}), the user takes over after each stop\n")
    print("| intervener | success % [95% Wilson] | steps driven per episode | episode length |")
    print("|---|---|---|---|")
    for name, rows in results.items():
        wins = sum(r["success"] for r in rows)
        low, high = wilson_interval(wins, len(rows))
        print(f"| {name} | {100 * wins / len(rows):.1f} [{100 * low:.1f}, {100 * high:.1f}] | "
              f"{np.mean([r['intervention_steps'] for r in rows]):.1f} | {np.mean([r['steps'] for r in rows]):.1f} |")
    a = np.array([r["success"] for r in results["keyboard"]])
    b = np.array([r["success"] for r in results["expert"]])
    print(f"\nkeyboard - expert: {100 * (a.mean() - b.mean()):+.1f} points "
          f"(McNemar's exact p = {mcnemar_exact(a, b):.3f}, paired by episode)")


if __name__ == "__main__":
    main()
