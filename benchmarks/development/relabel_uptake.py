"""Did retraining take the corrections in? Policy actions at the relabeled states, side by side.

For each seed of a finished experiment, at every relabeled pre-intervention step (its state, the
robot's original action a0 and the relabeled action a1 = a0 + unit move), the component of
(policy action - a0) along the move u = (a1 - a0)/|a1 - a0| (arm dimensions), averaged: the
share of the correction a policy has learned. A policy that ignores the relabel scores ~0 (the
robot's own action), one that fits it scores |a1 - a0| (~0.2). Each policy is scored on the
relabeled states of its own seed (data it trained on) and of the other seeds (unseen states).

    .venv/bin/python benchmarks/development/relabel_uptake.py runs/exp/table1_can --task can \
        --relabel interact_long__relabel_embedded_onedim_original_basic_s0.2 \
        --method bc-self-imitation --method olaf-long-feedback [--epochs 10 20]

With ``--epochs``, each method is scored at each of those epochs' checkpoints (uptake against the
training budget) instead of at its selected checkpoint.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from olaf.data.hdf5 import episode_names, open_dataset
from olaf.data.sequence import SequenceDataset
from olaf.policies.checkpoint import load_policy


def relabeled_steps(path: Path, obs_keys: tuple[str, ...], history: int) -> tuple[dict, np.ndarray, np.ndarray]:
    """(observation windows, original actions, relabeled actions) at the relabeled steps."""
    data = SequenceDataset([path], obs_keys, history)
    originals, status = [], []
    with open_dataset(path) as f:
        for name in episode_names(f):
            group = f["data"][name]
            originals.append(group["relabel_original_actions"][()])
            status.append(group["relabel_status"][()])
    index = np.flatnonzero(np.concatenate(status) == 1)
    obs, actions, _ = data.batch(index)
    return obs, np.concatenate(originals)[index], actions


def uptake(policy, obs: dict, original: np.ndarray, relabeled: np.ndarray, samples: int = 8) -> float:
    move = (relabeled - original)[:, :6]
    norm = np.linalg.norm(move, axis=1)
    keep = norm > 1e-6
    u = move[keep] / norm[keep, None]
    torch.manual_seed(0)
    with torch.no_grad():
        tensors = {k: torch.as_tensor(v[keep]) for k, v in obs.items()}
        acts = np.mean([policy.act(tensors).numpy() for _ in range(samples)], axis=0)
    return float(np.mean(np.sum((acts[:, :6] - original[keep, :6]) * u, axis=1)))


def best_checkpoint(run: Path) -> Path:
    metrics = json.loads((run / "metrics.json").read_text())
    return run / f"epoch_{metrics['best_epoch']}.pt"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results")
    parser.add_argument("--task", default="can")
    parser.add_argument("--relabel", required=True, help="the relabeled dataset's key (file stem)")
    parser.add_argument("--method", action="append", required=True, help="method folder (slug), repeat")
    parser.add_argument("--epochs", type=int, nargs="+", help="score these epochs' checkpoints, not the selected one")
    args = parser.parse_args()
    root = Path(args.results) / args.task
    seeds = sorted(p.name for p in root.glob("seed*")
                   if all((p / f"{m}.done.json").exists() for m in args.method))  # finished seeds
    policies = {}
    for seed in seeds:
        policies[(seed, "pretrained")] = load_policy(root / seed / "pretrain" / "policy")[0]
        for method in args.method:
            for epoch in args.epochs or [None]:
                run = root / seed / method
                path = best_checkpoint(run) if epoch is None else run / f"epoch_{epoch}.pt"
                if not path.exists():
                    parser.error(f"{path} does not exist (the run saved epochs "
                                 f"{sorted(int(p.stem[6:]) for p in run.glob('epoch_*.pt'))})")
                policies[(seed, method if epoch is None else f"{method} @ epoch {epoch}")] = load_policy(path)[0]
    config = next(iter(policies.values())).config
    steps = {seed: relabeled_steps(root / seed / f"{args.relabel}.hdf5", config.obs_keys, config.history)
             for seed in seeds}
    target = np.mean([np.linalg.norm((r - o)[:, :6], axis=1).mean() for _, o, r in steps.values()])
    print(f"relabeled steps per seed: {[len(o) for _, o, _ in steps.values()]}; a policy that fits the "
          f"relabels scores {target:.3f}, one that keeps the robot's action 0\n")
    print("| policy | along the correction (mean ± std over seeds) | share of the correction |")
    print("|---|---|---|")
    names = [m if e is None else f"{m} @ epoch {e}" for m in args.method for e in args.epochs or [None]]
    for name in ["pretrained", *names]:
        own = [uptake(policies[(s, name)], *steps[s]) for s in seeds]
        print(f"| {name} | {np.mean(own):+.3f} ± {np.std(own):.3f} | {np.mean(own) / target:.0%} |")


if __name__ == "__main__":
    main()
