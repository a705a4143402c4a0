"""Where a fast-path step's time goes: cProfile of ``--steps`` Can steps with a fixed action.

    .venv/bin/python benchmarks/speed/profile_step.py [--task can] [--steps 100] [--stock]
    .venv/bin/python benchmarks/speed/profile_step.py --task coffee --steps 300 --breakdown

Prints the functions with the most own time (the profiler inflates Python-heavy parts); with
``--breakdown``, no profiler: wall-clock timers around robosuite's per-step methods and the fast
path's compiled substeps, in ms per step, and the share of the step each takes.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np

from olaf.envs import make_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="can")
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--stock", action="store_true", help="profile stock robosuite's env.step instead")
    parser.add_argument("--breakdown", action="store_true", help="timers, not the profiler (fast path)")
    args = parser.parse_args()
    env = make_env(args.task, fast=not args.stock)
    env.reset(seed=0)
    action = np.array([0.3, -0.2, 0.1, 0.05, 0.0, -0.1, 1.0])
    for _ in range(5):
        env.step(action)
    if args.breakdown:
        breakdown(env, action, args.steps)
        return
    profile = cProfile.Profile()
    profile.enable()
    for _ in range(args.steps):
        env.step(action)
    profile.disable()
    env.close()
    pstats.Stats(profile).sort_stats("tottime").print_stats(15)


def breakdown(env, action: np.ndarray, steps: int) -> None:
    stepper = env._step.__self__  # the fast path's FastStepper
    spent: dict[str, float] = {}

    def timed(name: str, fn):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - start
        return wrapper

    for name in ("_pre_action", "_update_observables", "_post_action", "_get_observations"):
        setattr(stepper.env, name, timed(f"robosuite {name}", getattr(stepper.env, name)))
    stepper._control = timed("fast _control (24 compiled substeps)", stepper._control)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(action)
    total = time.perf_counter() - start
    print(f"{env.name if hasattr(env, 'name') else ''} {steps} steps: {1000 * total / steps:.3f} ms/step")
    for name, seconds in spent.items():
        print(f"  {name:40s} {1000 * seconds / steps:.3f} ms/step ({100 * seconds / total:.0f}%)")
    rest = total - sum(spent.values())
    print(f"  {'the rest (mj_step1/mj_step2, the wrapper)':40s} {1000 * rest / steps:.3f} ms/step "
          f"({100 * rest / total:.0f}%)")
    # inside robosuite's policy step: its parts called alone, at the state the loop left
    robot = stepper.env.robots[0]
    arm = robot.composite_controller.part_controllers["right"]

    def per_call(fn, n: int = 500) -> float:
        start = time.perf_counter()
        for _ in range(n):
            fn()
        return 1e6 * (time.perf_counter() - start) / n

    def run_controller() -> None:
        arm.new_update = True
        arm.run_controller()

    policy_step = per_call(lambda: stepper.env._pre_action(action, True))
    goal = per_call(lambda: robot.composite_controller.set_goal(action))
    print(f"  inside _pre_action, called alone: all {policy_step:.0f} us; the arm's run_controller "
          f"{per_call(run_controller):.0f} us; set_goal {goal:.0f} us")


if __name__ == "__main__":
    main()
