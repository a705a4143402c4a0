from __future__ import annotations

import pytest

from olaf.collect import run_expert_episode
from olaf.envs import make_env, make_expert
from olaf.envs.expert import ExpertConfig


@pytest.mark.parametrize("task", ["can", "square", "threading", "coffee"])
def test_expert_succeeds_on_one_episode(task: str) -> None:
    env = make_env(task)
    episode = run_expert_episode(env, make_expert(env), seed=0)
    assert episode.attrs["success"]
    assert len(episode) <= env.horizon
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("task", ["can", "square", "threading", "coffee"])
def test_expert_success_rate_over_20_seeds(task: str) -> None:
    env = make_env(task)
    expert = make_expert(env)
    successes = sum(run_expert_episode(env, expert, seed=s).attrs["success"] for s in range(20))
    env.close()
    assert successes >= 18, f"{task} expert succeeded {successes}/20"


def test_noise_makes_demos_worse_but_reproducible() -> None:
    env = make_env("can")
    noisy = make_expert(env, ExpertConfig(noise=0.6, jitter=0.02))
    a = run_expert_episode(env, noisy, seed=1)
    b = run_expert_episode(env, noisy, seed=1)
    clean = run_expert_episode(env, make_expert(env), seed=1)
    assert (a.actions == b.actions).all()
    assert len(a) > len(clean) or not a.attrs["success"]
    env.close()


def test_expert_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="noise"):
        ExpertConfig(noise=2.0)
    with pytest.raises(ValueError, match="jitter"):
        ExpertConfig(jitter=-0.1)
