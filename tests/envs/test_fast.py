"""The fast step path computes what stock robosuite computes: same states, observations, rewards."""

from __future__ import annotations

import numpy as np
import pytest

from olaf.envs import make_env
from olaf.envs.fast import FastPathUnsupported


def _rollout(task: str, fast: bool, actions: np.ndarray, seeds: tuple[int, ...]) -> dict[str, np.ndarray]:
    env = make_env(task, fast=fast)
    states, obs, rewards = [], [], []
    try:
        for seed in seeds:  # a reset between episodes: robosuite rebuilds its controllers there
            env.reset(seed=seed)
            for action in actions:
                result = env.step(action)
                states.append(env.get_state())
                obs.append(np.concatenate([v.ravel() for v in result.obs.values()]))
                rewards.append(result.reward)
    finally:
        env.close()
    return {"states": np.array(states), "obs": np.array(obs), "rewards": np.array(rewards)}


@pytest.mark.parametrize("task", ["can", "square", "threading", "coffee"])
def test_fast_steps_match_stock_robosuite(task: str) -> None:
    actions = np.clip(np.random.default_rng(7).normal(0.0, 0.6, size=(60, 7)), -1, 1)
    actions[30:, 6] = 1.0  # close the gripper for the second half: contacts, the gripper controller
    stock = _rollout(task, False, actions, seeds=(0, 1))
    fast = _rollout(task, True, actions, seeds=(0, 1))
    for key in ("states", "obs", "rewards"):
        assert np.abs(stock[key] - fast[key]).max() <= 1e-9, key


def test_fast_is_the_default_and_stock_is_one_switch_away() -> None:
    fast, stock = make_env("can"), make_env("can", fast=False)
    try:
        assert fast.config.fast and fast._step.__self__.__class__.__name__ == "FastStepper"
        assert stock._step == stock.env.step
    finally:
        fast.close()
        stock.close()


def test_what_the_fast_path_does_not_compute_is_refused_with_the_reason() -> None:
    with pytest.raises(FastPathUnsupported, match="lite_physics=False.*fast=False"):
        make_env("can", extra={"lite_physics": False})
    env = make_env("can", fast=False, extra={"lite_physics": False})  # stock robosuite still runs it
    env.reset(seed=0)
    env.step(np.zeros(7))
    env.close()


@pytest.mark.slow
def test_a_pretrained_policy_succeeds_on_the_same_100_seeds_either_way(tmp_path) -> None:
    from olaf.evaluate import evaluate
    from olaf.pretrain import pretrain

    pretrain("can", tmp_path, seed=0, eval_n=0, progress=False)
    fast = evaluate(tmp_path / "policy", "can", n=100, workers=2, progress=False)
    stock = evaluate(tmp_path / "policy", "can", n=100, workers=2, progress=False, fast=False)
    assert 0 < fast.successes < 100, "a policy that sometimes fails, so outcomes can differ"
    assert fast.episodes == stock.episodes  # every seed: success, length, final stage
