"""Does it matter where the corrections were? Success of test rollouts that pass near a corrected
state against those that do not, for the policies of a finished experiment.

    .venv/bin/python benchmarks/development/near_corrected.py runs/exp/test4_runs_can --task can \\
        --relabel interact_long__relabel_embedded_onedim_original_basic_s0.2 \\
        --method bc-self-imitation --method olaf-long-feedback [--seeds 26 27] [--radius 0.02 0.05]

For each seed, each method's selected checkpoint (run 0 where a cell trained several) is rolled
out again on the test rollouts' own seeds, recording the end effector's and the object's positions
at every step; the outcomes must equal the ones the experiment stored (printed as a check). The
corrected states are the seed's relabeled steps (the K steps before each stop). A rollout is
*near* at radius r when at some step both its end effector and its object lie within r (metres)
of one corrected state's. Printed: per method, near and far rollouts and their success rates; and
each method minus the first, paired by rollout seed, on the seeds where the *first* method's
rollout came near (a split that does not depend on the method compared) and on the rest. If OLAF's
relabels teach something local, its gain should sit in the near rollouts.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from olaf.data.hdf5 import episode_names, open_dataset
from olaf.evaluate import make_eval_env, rollout
from olaf.policies.checkpoint import load_policy
from olaf.policies.runner import PolicyRunner
from olaf.stats import t_interval

OBJECT_POS = slice(0, 3)  # robosuite's object-state starts with the task object's position


def corrected_states(path: Path) -> np.ndarray:
    """(n, 6): end-effector and object positions at the relabeled steps of ``path``."""
    rows = []
    with open_dataset(path) as f:
        for name in episode_names(f):
            group = f["data"][name]
            keep = group["relabel_status"][()] == 1
            if keep.any():
                obs = group["obs"]
                rows.append(np.hstack([obs["robot0_eef_pos"][()][keep], obs["object"][()][keep][:, OBJECT_POS]]))
    return np.vstack(rows) if rows else np.zeros((0, 6))


def closest(path: np.ndarray, corrected: np.ndarray) -> float:
    """Over a rollout's steps and the corrected states: the smallest max(|eef - eef_c|, |obj - obj_c|)."""
    if not len(corrected):
        return float("inf")
    eef = np.linalg.norm(path[:, None, :3] - corrected[None, :, :3], axis=-1)
    obj = np.linalg.norm(path[:, None, 3:] - corrected[None, :, 3:], axis=-1)
    return float(np.maximum(eef, obj).min())


def trajectories(checkpoint: Path, task: str, seeds: list[int], label: str) -> tuple[np.ndarray, list[np.ndarray]]:
    policy, _ = load_policy(checkpoint)
    runner, env = PolicyRunner(policy), make_eval_env(policy, task, horizon=None, video=False)
    outcomes, paths = [], []
    try:
        for seed in tqdm(seeds, desc=label, unit="ep", leave=False):
            seen: list[dict[str, np.ndarray]] = []
            outcomes.append(rollout(env, runner, seed, observations=seen)["success"])
            paths.append(np.array([np.hstack([o["robot0_eef_pos"], o["object"][OBJECT_POS]]) for o in seen]))
    finally:
        env.close()
    return np.array(outcomes, dtype=bool), paths


def cell_checkpoint(seed_dir: Path, method: str) -> tuple[Path, dict]:
    """The checkpoint a cell's (first) training run was scored with, and that run's stored test."""
    marker = json.loads((seed_dir / f"{method}.done.json").read_text())
    run = marker["train_runs"][0] if marker.get("train_runs") else marker
    if "selected_epoch" not in run or "test_outcomes" not in run:
        raise SystemExit(f"{seed_dir / method}: no checkpoint chosen on validation rollouts with test outcomes")
    return seed_dir / method / f"epoch_{run['selected_epoch']}.pt", run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", type=Path)
    parser.add_argument("--task", default="can")
    parser.add_argument("--relabel", required=True, help="the relabeled dataset's key (file stem)")
    parser.add_argument("--method", action="append", required=True,
                        help="method folder (slug), repeat; the first is the base")
    parser.add_argument("--seeds", type=int, nargs="+", help="pipeline seeds (default: every finished one)")
    parser.add_argument("--radius", type=float, nargs="+", default=[0.02, 0.05])
    parser.add_argument("--rollouts", type=int, help="only the first N test rollouts of each cell (default: all)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    root = args.results / args.task
    seeds = args.seeds or sorted(int(p.name[4:]) for p in root.glob("seed*")
                                 if all((p / f"{m}.done.json").exists() for m in args.method))
    if not seeds:
        parser.error(f"no seed under {root} has finished {args.method}")
    distance: dict[str, list[np.ndarray]] = {m: [] for m in args.method}
    success: dict[str, list[np.ndarray]] = {m: [] for m in args.method}
    for seed in seeds:
        seed_dir = root / f"seed{seed}"
        corrected = corrected_states(seed_dir / f"{args.relabel}.hdf5")
        print(f"seed {seed}: {len(corrected)} corrected states")
        for method in args.method:
            checkpoint, run = cell_checkpoint(seed_dir, method)
            test = np.array(run["test_outcomes"][:args.rollouts], dtype=bool)
            rollout_seeds = list(range(run["test_seed"], run["test_seed"] + len(test)))
            outcomes, paths = trajectories(checkpoint, args.task, rollout_seeds, f"seed {seed} {method}")
            print(f"  {method}: {outcomes.mean():.0%} success; equal to the stored test outcomes on "
                  f"{int((outcomes == test).sum())}/{len(test)} rollouts")
            distance[method].append(np.array([closest(p, corrected) for p in paths]))
            success[method].append(outcomes)
    base = args.method[0]
    for r in args.radius:
        print(f"\nradius {r} m: rollouts near a corrected state (success %), and far ones, over seeds {seeds}\n")
        print("| Method | near: n | near: success | far: n | far: success |")
        print("|---|---|---|---|---|")
        for m in args.method:
            near, ok = np.concatenate(distance[m]) <= r, np.concatenate(success[m])
            print(f"| {m} | {near.sum()} | {_rate(ok[near])} | {(~near).sum()} | {_rate(ok[~near])} |")
        print(f"\nminus {base}, paired by rollout, split by whether {base}'s rollout came near "
              "(mean over rollouts; t over seeds of each seed's difference)\n")
        print(f"| Method | {base} near: n | difference | {base} far: n | difference |")
        print("|---|---|---|---|---|")
        for m in args.method[1:]:
            cols = []
            for want_near in (True, False):
                per_seed, n = [], 0
                for d_base, ok_base, ok in zip(distance[base], success[base], success[m], strict=True):
                    pick = (d_base <= r) == want_near
                    n += int(pick.sum())
                    if pick.any():
                        per_seed.append(100 * float(ok[pick].mean() - ok_base[pick].mean()))
                low, high = t_interval(np.array(per_seed))
                mean = np.mean(per_seed) if per_seed else float("nan")
                cols += [str(n), f"{mean:+.1f} [{low:+.1f}, {high:+.1f}]"]
            print(f"| {m} | " + " | ".join(cols) + " |")


def _rate(ok: np.ndarray) -> str:
    return f"{100 * ok.mean():.0f}%" if len(ok) else "-"


if __name__ == "__main__":
    main()
