"""Where a fast-path step's time goes: cProfile of ``--steps`` Can steps with a fixed action.

    .venv/bin/python benchmarks/profile_step.py [--task can] [--steps 100] [--stock]

Prints the functions with the most own time (the profiler inflates Python-heavy parts).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats

import numpy as np

from olaf.envs import make_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="can")
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--stock", action="store_true", help="profile stock robosuite's env.step instead")
    args = parser.parse_args()
    env = make_env(args.task, fast=not args.stock)
    env.reset(seed=0)
    action = np.array([0.3, -0.2, 0.1, 0.05, 0.0, -0.1, 1.0])
    for _ in range(5):
        env.step(action)
    profile = cProfile.Profile()
    profile.enable()
    for _ in range(args.steps):
        env.step(action)
    profile.disable()
    env.close()
    pstats.Stats(profile).sort_stats("tottime").print_stats(15)


if __name__ == "__main__":
    main()
