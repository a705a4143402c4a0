"""Training samples/s of each policy preset, and rollout steps/s of a policy vs raw env stepping.

    .venv/bin/python benchmarks/speed/policy_speed.py --data demos.hdf5 [--threads 1] [--steps 30] \
        [--devices cpu,cuda] [--precision bf16] [--images]

Training: batches from the dataset through forward, backward and Adam, after 3 warm-up steps, on
each of ``--devices`` side by side (``auto`` picks a GPU when torch sees one; a device torch
cannot use is one clear error). ``--images`` also trains on the dataset's agentview camera (a
dataset from ``collect-demos --cameras``).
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
from olaf.errors import OlafError
from olaf.policies import POLICY_CONFIGS
from olaf.policies.base import BCPolicy, Normalization
from olaf.policies.checkpoint import build_policy
from olaf.policies.device import autocast, resolve_device
from olaf.policies.runner import PolicyRunner


def train_speed(policy_name: str, preset: str, data_path: str, steps: int, device: torch.device | None = None,
                precision: str = "fp32", images: bool = False) -> tuple[float, int, float, BCPolicy]:
    overrides = {"obs_keys": ["object", "robot0_eef_pos", "agentview_image"]} if images else {}
    config = POLICY_CONFIGS.load(policy_name).preset(preset, **overrides)
    data = SequenceDataset([data_path], config.obs_keys, config.history)
    policy = build_policy(policy_name, asdict(config), data.obs_shapes, Normalization.fit(data.obs))
    device = device or torch.device("cpu")
    policy.to(device)
    optimizer = torch.optim.Adam(policy.parameters(), lr=config.lr)
    rng = np.random.default_rng(0)
    policy.train()

    def step() -> None:
        obs, actions, _ = data.batch(rng.integers(0, len(data), config.batch_size))
        with autocast(device, precision):
            loss = policy.nll({k: torch.as_tensor(v).to(device) for k, v in obs.items()},
                              torch.as_tensor(actions).to(device)).float().mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    def sync() -> None:
        if device.type == "cuda":
            torch.cuda.synchronize(device)

    for _ in range(3):
        step()
    sync()
    start = time.perf_counter()
    for _ in range(steps):
        step()
    sync()
    seconds = (time.perf_counter() - start) / steps
    policy.to("cpu")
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
    parser.add_argument("--devices", default="cpu", help="comma-separated: cpu, auto, cuda, cuda:N, mps")
    parser.add_argument("--precision", default="fp32", choices=["fp32", "bf16"])
    parser.add_argument("--images", action="store_true", help="also train on the agentview camera")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    devices = [resolve_device(name) for name in args.devices.split(",")]
    print(f"torch threads: {args.threads}; devices {', '.join(map(str, devices))}; {args.precision}\n")
    print("| policy | preset | observations | device | samples/s |")
    print("|---|---|---|---|---|")
    for name in ("mlp-gmm", "transformer-gmm"):
        for preset in ("cpu", "gpu"):
            for images in (False, True) if args.images else (False,):
                for device in devices:
                    samples, *_ = train_speed(name, preset, args.data, args.steps, device, args.precision, images)
                    print(f"| {name} | {preset} | {'low-dim + agentview' if images else 'low-dim'} | {device} | "
                          f"{samples:.0f} |", flush=True)
    print()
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
    try:
        main()
    except OlafError as exc:
        raise SystemExit(f"policy_speed: {exc}") from None
