"""Step time: stock robosuite, olaf's fast path and the physics floor, side by side in one run.

    .venv/bin/python benchmarks/speed/env_step.py [--steps 300] [--tasks can square] [--eval-n 20] \
        [--no-experts] [--rounds 3]
    .venv/bin/python benchmarks/speed/env_step.py --no-steps --no-experts --eval-n 24 --batch 8     # evaluation only

Per task, low-dim and with the two 84x84 cameras, the same random actions from the same seed:
``stock`` is the olaf task stepped through robosuite's ``env.step`` (``fast=False``), ``fast``
the same task through ``olaf.envs.fast`` (the default), ``floor`` the same number of bare
``mujoco.mj_step`` calls on the env's own model and data (no controller, no observables: what
no controller can beat). Each is the fastest of ``--rounds`` runs taken in turn. Then end-to-end evaluation
(``olaf.evaluate.evaluate``, one process) of an mlp-gmm and a transformer-gmm policy, stock vs
fast vs fast with ``--batch`` environments sharing forward passes, in rollouts/s on the same seeds,
and each expert's success over ``--seeds`` seeds.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from olaf.collect import run_expert_episode
from olaf.envs import make_env, make_expert


def _actions(steps: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, size=(steps, 7))


def _ms_per_step(step, actions: np.ndarray) -> float:
    for action in actions[:10]:  # warm-up
        step(action)
    start = time.perf_counter()
    for action in actions:
        step(action)
    return (time.perf_counter() - start) / len(actions) * 1000.0


def step_times(task: str, cameras: bool, steps: int, rounds: int = 3) -> dict[str, float]:
    """ms/step of stock, fast and floor, each the fastest of ``rounds`` runs taken in turn (the
    minimum is what the code costs; a busy machine only adds to it, and to all three alike)."""
    actions = _actions(steps)
    envs = {name: make_env(task, cameras=cameras, fast=fast) for name, fast in (("stock", False), ("fast", True))}
    sim = envs["fast"].env.sim
    model, data = sim.model._model, sim.data._data
    substeps = int(envs["fast"].env.control_timestep / envs["fast"].env.model_timestep)

    def bare(_action: np.ndarray) -> None:
        for _ in range(substeps):
            mujoco.mj_step(model, data)

    out: dict[str, float] = {}
    for _ in range(rounds):
        for name, env in envs.items():
            env.reset(seed=0)
            out[name] = min(out.get(name, np.inf), _ms_per_step(env.step, actions))
        envs["fast"].reset(seed=0)
        out["floor"] = min(out.get("floor", np.inf), _ms_per_step(bare, actions))
    for env in envs.values():
        env.close()
    return out


def eval_rates(eval_n: int, batch: int) -> list[tuple[str, float, float, float, int, int, int]]:
    """(policy, stock / fast / fast batched rollouts/s, their successes) on Can."""
    from olaf.collect import CollectConfig, collect_demos
    from olaf.evaluate import evaluate
    from olaf.train import TrainConfig, train

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        demos = Path(tmp) / "demos.hdf5"
        collect_demos(CollectConfig(task="can", n=5, noise=0.3, jitter=0.01), demos, progress=False)
        for policy in ("mlp-gmm", "transformer-gmm"):
            run = Path(tmp) / policy
            train(TrainConfig(data=[str(demos)], policy=policy, epochs=2, steps_per_epoch=50), run, progress=False)
            results = {}
            for side, fast, size in (("stock", False, 1), ("fast", True, 1), ("batched", True, batch)):
                start = time.perf_counter()
                result = evaluate(run, "can", n=eval_n, progress=False, fast=fast, batch=size)
                results[side] = (eval_n / (time.perf_counter() - start), result)
            assert results["fast"][1].episodes == results["stock"][1].episodes, "fast and stock rollouts differ"
            rows.append((policy, *(results[k][0] for k in ("stock", "fast", "batched")),
                         *(results[k][1].successes for k in ("stock", "fast", "batched"))))
    return rows


def expert_stats(task: str, seeds: int) -> tuple[int, float]:
    env = make_env(task)
    expert = make_expert(env)
    episodes = [run_expert_episode(env, expert, seed=s) for s in range(seeds)]
    env.close()
    return sum(e.attrs["success"] for e in episodes), float(np.mean([len(e) for e in episodes]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--eval-n", type=int, default=20, help="rollouts per evaluation row (0: skip)")
    parser.add_argument("--no-experts", action="store_true", help="skip the expert table")
    parser.add_argument("--tasks", nargs="+", default=["can", "square", "threading", "coffee"])
    parser.add_argument("--rounds", type=int, default=3, help="step timings: the fastest of this many runs")
    parser.add_argument("--batch", type=int, default=8, help="environments per process in the batched column")
    parser.add_argument("--no-steps", action="store_true", help="skip the step timings")
    args = parser.parse_args()
    print("| task | cameras | stock ms/step | fast ms/step | floor ms/step | stock/fast | fast/floor |")
    print("|---|---|---|---|---|---|---|")
    for task in [] if args.no_steps else args.tasks:
        for cameras in (False, True):
            t = step_times(task, cameras, args.steps if not cameras else args.steps // 3, args.rounds)
            print(f"| {task} | {'2 x 84x84' if cameras else 'none'} | {t['stock']:.2f} | {t['fast']:.2f} | "
                  f"{t['floor']:.2f} | {t['stock'] / t['fast']:.2f} | {t['fast'] / t['floor']:.2f} |", flush=True)
    if args.eval_n:
        print()
        print(f"| policy (Can, {args.eval_n} rollouts, 1 process) | stock rollouts/s | fast rollouts/s | "
              f"fast, batch {args.batch} | fast/stock | batched/fast | successes stock / fast / batched |")
        print("|---|---|---|---|---|---|---|")
        for policy, stock, fast, batched, s_ok, f_ok, b_ok in eval_rates(args.eval_n, args.batch):
            print(f"| {policy} | {stock:.2f} | {fast:.2f} | {batched:.2f} | {fast / stock:.2f} | {batched / fast:.2f} "
                  f"| {s_ok} / {f_ok} / {b_ok} |", flush=True)
    if not args.no_experts:
        print()
        print(f"| task | expert success ({args.seeds} seeds) | mean episode length | horizon |")
        print("|---|---|---|---|")
        for task in args.tasks:
            successes, length = expert_stats(task, args.seeds)
            horizon = make_env(task).horizon
            print(f"| {task} | {successes}/{args.seeds} | {length:.0f} | {horizon} |")


if __name__ == "__main__":
    main()
