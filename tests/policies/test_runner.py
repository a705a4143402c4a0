"""The batched runner: a rollout's actions do not depend on the batch it shares passes with."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from olaf.errors import OlafError
from olaf.policies.base import Normalization
from olaf.policies.runner import WIDTH, BatchedRunner, PolicyRunner

DIM = 23  # Can's low-dim observation


def _policy(kind: str):
    torch.manual_seed(0)
    norm = Normalization({"object": ([0.0] * DIM, [1.0] * DIM)})
    if kind == "mlp-gmm":
        from olaf.policies.mlp_gmm import MLPGMMConfig, MLPGMMPolicy

        return MLPGMMPolicy(MLPGMMConfig.preset("cpu", obs_keys=("object",)), {"object": (DIM,)}, norm)
    from olaf.policies.transformer_gmm import TransformerGMMConfig, TransformerGMMPolicy

    return TransformerGMMPolicy(TransformerGMMConfig.preset("cpu", obs_keys=("object",)), {"object": (DIM,)}, norm)


def _run(runner: BatchedRunner, streams: dict[int, tuple[int, np.ndarray]], steps: int) -> dict[int, np.ndarray]:
    """Each slot's actions over ``steps`` steps of its observation stream (seed, (steps, DIM))."""
    for slot, (seed, _) in streams.items():
        runner.reset(slot, seed)
    out = {slot: [] for slot in streams}
    for t in range(steps):
        acts = runner.act({slot: {"object": obs[t]} for slot, (_, obs) in streams.items()})
        for slot, action in acts.items():
            out[slot].append(action)
    return {slot: np.array(a) for slot, a in out.items()}


@pytest.mark.parametrize("kind", ["mlp-gmm", "transformer-gmm"])
def test_a_rollouts_actions_do_not_depend_on_its_batch(kind: str) -> None:
    torch.set_num_threads(1)
    policy = _policy(kind)
    rng = np.random.default_rng(0)
    streams = [(seed, 3.0 * rng.standard_normal((12, DIM)).astype(np.float32)) for seed in range(7)]
    alone = _run(BatchedRunner(policy, 1), {0: streams[0]}, 12)[0]
    # seven rollouts (two passes a step, the second padded), the first in another slot
    together = _run(BatchedRunner(policy, 7), {(i + 3) % 7: s for i, s in enumerate(streams)}, 12)
    np.testing.assert_array_equal(together[3], alone)
    # the same rollout beside others in a runner of two
    pair = _run(BatchedRunner(policy, 2), {1: streams[0], 0: streams[5]}, 12)
    np.testing.assert_array_equal(pair[1], alone)
    np.testing.assert_array_equal(pair[0], together[(5 + 3) % 7])
    # each slot draws from its own seed: two slots on one stream with other seeds differ
    twins = _run(BatchedRunner(policy, 2), {0: streams[0], 1: (99, streams[0][1])}, 12)
    assert not np.array_equal(twins[0], twins[1])  # the low-noise draws at least differ
    np.testing.assert_array_equal(twins[0], alone)
    # one-row inference (PolicyRunner) is another computation: equal up to round-off only
    single = PolicyRunner(policy)
    single.reset(0)
    one = np.array([single.act({"object": o}) for o in streams[0][1]])
    assert np.abs(one - alone).max() < 1e-4


def test_the_batched_runner_refuses_nothing_to_do() -> None:
    with pytest.raises(OlafError, match="at least one slot"):
        BatchedRunner(_policy("mlp-gmm"), 0)
    with pytest.raises(OlafError, match="at least one live slot"):
        BatchedRunner(_policy("mlp-gmm"), 2).act({})
    assert WIDTH >= 4


class _Recording(BatchedRunner):
    """Keeps each seed's actions."""

    def __init__(self, policy, slots: int) -> None:
        super().__init__(policy, slots)
        self.seed_of: dict[int, int] = {}
        self.actions: dict[int, list[np.ndarray]] = {}

    def reset(self, slot: int, seed: int) -> None:
        super().reset(slot, seed)
        self.seed_of[slot] = seed
        self.actions[seed] = []

    def act(self, obs):
        acts = super().act(obs)
        for slot, action in acts.items():
            self.actions[self.seed_of[slot]].append(action)
        return acts


def test_batched_rollouts_give_every_batch_size_the_same_episodes(can_policy: Path) -> None:
    from olaf.envs import make_env
    from olaf.envs.base import EnvConfig
    from olaf.evaluate import batched_rollouts, evaluate
    from olaf.policies.checkpoint import load_policy

    policy, _ = load_policy(can_policy)
    seeds = list(range(500, 505))
    runs = {}
    for batch in (2, 5):
        envs = [make_env(EnvConfig(task="can", horizon=40)) for _ in range(batch)]
        runner = _Recording(policy, batch)
        runs[batch] = (batched_rollouts(envs, runner, seeds), runner.actions)
        for env in envs:
            env.close()
    assert [e["seed"] for e in runs[2][0]] == seeds and runs[2][0] == runs[5][0]
    for seed in seeds:  # every action of every rollout, to the bit
        np.testing.assert_array_equal(np.array(runs[2][1][seed]), np.array(runs[5][1][seed]))
    assert len(runs[2][1][500]) == runs[2][0][0]["length"]
    two_workers = evaluate(can_policy, "can", n=5, seed=500, horizon=40, batch=3, workers=2, progress=False)
    assert two_workers.episodes == runs[2][0]
    with pytest.raises(OlafError, match="batch must be >= 1"):
        evaluate(can_policy, "can", n=5, batch=0)
