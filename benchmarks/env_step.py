"""Step time of olaf's task wrapper vs raw robosuite on the same task, side by side in one run.

    .venv/bin/python benchmarks/env_step.py [--steps 300] [--tasks can square]

Both sides take the same random actions from the same seed; raw robosuite is built with the same
controller and settings (and, with cameras, the same two 84x84 cameras at stock render quality,
while the wrapper turns off multisampling, shadows and reflections). Also measures each expert's
success and mean episode length over 20 seeds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from olaf.collect import run_expert_episode
from olaf.envs import make_env, make_expert
from olaf.envs.robosuite_import import robosuite


def _time_steps(step, steps: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(steps, 7))
    start = time.perf_counter()
    for action in actions:
        step(action)
    return (time.perf_counter() - start) / steps * 1000.0


def step_times(task: str, cameras: bool, steps: int) -> tuple[float, float]:
    """ms/step for the wrapper, then for raw robosuite (one env alive at a time: two offscreen
    GL contexts in one process would render into whichever was made current last)."""
    ours = make_env(task, cameras=cameras)
    ours.reset(seed=0)
    kwargs = dict(ours._kwargs)
    scene_cls = type(ours.env)
    _time_steps(ours.step, 10)
    ms_ours = _time_steps(ours.step, steps)
    ours.close()
    if ours.robosuite_env in robosuite.ALL_ENVIRONMENTS:
        raw = robosuite.make(ours.robosuite_env, **kwargs)
    else:  # our authored tasks: the same robosuite env class, without the olaf wrapper
        raw = scene_cls(success_fn=None, **kwargs)
    raw.reset()
    _time_steps(raw.step, 10)
    ms_raw = _time_steps(raw.step, steps)
    raw.close()
    return ms_ours, ms_raw


def expert_stats(task: str, seeds: int) -> tuple[int, float]:
    env = make_env(task)
    expert = make_expert(env)
    episodes = [run_expert_episode(env, expert, seed=s) for s in range(seeds)]
    env.close()
    return sum(e.attrs["success"] for e in episodes), float(np.mean([len(e) for e in episodes]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--tasks", nargs="+", default=["can", "square", "threading", "coffee"])
    args = parser.parse_args()
    print("| task | cameras | olaf ms/step | raw robosuite ms/step | ratio olaf/raw |")
    print("|---|---|---|---|---|")
    for task in args.tasks:
        for cameras in (False, True):
            ours, raw = step_times(task, cameras, args.steps if not cameras else args.steps // 3)
            print(f"| {task} | {'2 x 84x84' if cameras else 'none'} | {ours:.1f} | {raw:.1f} | {ours / raw:.2f} |")
    print()
    print(f"| task | expert success ({args.seeds} seeds) | mean episode length | horizon |")
    print("|---|---|---|---|")
    for task in args.tasks:
        successes, length = expert_stats(task, args.seeds)
        horizon = make_env(task).horizon
        print(f"| {task} | {successes}/{args.seeds} | {length:.0f} | {horizon} |")


if __name__ == "__main__":
    main()
