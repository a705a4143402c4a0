"""Training samples/s of each policy preset, and rollout steps/s of a policy vs raw env stepping.

    .venv/bin/python benchmarks/policy_speed.py --data demos.hdf5 [--threads 1] [--steps 30]

Training: batches from the dataset through forward, backward and Adam, after 3 warm-up steps.
Rollouts: the same task stepped with random actions (env only) and with a trained policy choosing
the actions (env + policy), in one run, so the ratio is the policy's cost on top of simulation.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict

import numpy as np
import torch

from olaf.data.sequence import SequenceDataset
from olaf.envs import make_env
from olaf.policies import POLICY_CONFIGS
from olaf.policies.base import BCPolicy, Normalization
from olaf.policies.checkpoint import build_policy
from olaf.policies.runner import PolicyRunner


def train_speed(policy_name: str, preset: str, data_path: str, steps: int) -> tuple[float, int, float, BCPolicy]:
    config = POLICY_CONFIGS.load(policy_name).preset(preset)
    data = SequenceDataset([data_path], config.obs_keys, config.history)
    policy = build_policy(policy_name, asdict(config), data.obs_shapes, Normalization.fit(data.obs))
    optimizer = torch.optim.Adam(policy.parameters(), lr=config.lr)
    rng = np.random.default_rng(0)
    policy.train()

    def step() -> None:
        obs, actions, _ = data.batch(rng.integers(0, len(data), config.batch_size))
        loss = policy.nll({k: torch.as_tensor(v) for k, v in obs.items()}, torch.as_tensor(actions)).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    for _ in range(3):
        step()
    start = time.perf_counter()
    for _ in range(steps):
        step()
    seconds = (time.perf_counter() - start) / steps
    n_params = sum(p.numel() for p in policy.parameters())
    return config.batch_size / seconds, n_params, seconds, policy


def rollout_speed(task: str, policy: BCPolicy, steps: int) -> tuple[float, float]:
    env = make_env(task)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, 7))
    raw = steps / (time.perf_counter() - start)
    runner = PolicyRunner(policy.eval())
    obs = env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        obs = env.step(runner.act(obs)).obs
    with_policy = steps / (time.perf_counter() - start)
    env.close()
    return raw, with_policy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--data", required=True)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--rollout-steps", type=int, default=300)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch threads: {args.threads}\n")
    print("| policy | preset | parameters | batch | s/step | samples/s | env steps/s (random) | "
          "env+policy steps/s | ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    task = SequenceDataset([args.data], ["object"], 1).task
    for name in ("mlp-gmm", "transformer-gmm"):
        for preset in ("cpu", "gpu"):
            samples, n_params, seconds, policy = train_speed(name, preset, args.data, args.steps)
            raw, with_policy = rollout_speed(task, policy, args.rollout_steps)
            batch = policy.config.batch_size
            print(f"| {name} | {preset} | {n_params / 1e6:.2f}M | {batch} | {seconds:.3f} | {samples:.0f} | "
                  f"{raw:.0f} | {with_policy:.0f} | {with_policy / raw:.2f} |", flush=True)


if __name__ == "__main__":
    main()
