from __future__ import annotations

import numpy as np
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


def _teacher_until_it_closes(env, seed: int):
    """Drive the task's teacher from reset until it starts closing on the object (the gripper open)."""
    teacher = make_expert(env, reference="teacher")
    env.reset(seed=seed)
    for _ in range(200):
        action = teacher.act()
        if teacher.phase == "close":
            return teacher
        env.step(action)
    raise AssertionError(f"the {env.name} teacher never reached the object")


def _teacher_at_grasp_height(env):
    return _teacher_until_it_closes(env, seed=3)


def test_teacher_drives_can_from_reset() -> None:
    env = make_env("can")
    episode = run_expert_episode(env, make_expert(env, reference="teacher"), seed=0)
    assert episode.attrs["success"]
    env.close()


def test_teacher_labels_a_state_the_same_whatever_came_before_and_the_plan_does_not() -> None:
    env = make_env("can")
    teacher = _teacher_at_grasp_height(env)
    state = env.get_state()
    fresh = make_expert(env, reference="teacher").act()
    assert np.array_equal(teacher.act(), fresh)  # history-free: the same action as a new teacher's
    assert fresh[6] > 0 and np.linalg.norm(fresh[:3]) < 0.5  # open gripper around the can: close it
    # The plan expert at the same state after a "failed" close (its lift phase, as after 8 steps
    # of closing) heads up to its carry height instead: the label depends on its own history.
    plan = make_expert(env)
    plan.goto("lift")
    plan.sync()
    env.set_state(state)
    assert plan.act()[2] > 0.5
    env.close()


def test_teacher_comes_straight_down_over_the_can_but_not_beside_it() -> None:
    env = make_env("can")
    teacher = _teacher_at_grasp_height(env)
    assert teacher.phase == "close"
    # 4 cm above the can, centred: it comes down (no detour up through a hover point)
    can = env.can_pos
    teacher.env._obs["robot0_eef_pos"] = can + np.array([0.0, 0.0, 0.04])
    assert teacher.act()[2] < -0.3 and teacher.phase == "descend"
    # 3 cm beside the can and low: it rises toward the funnel above the can while moving over it
    teacher.env._obs["robot0_eef_pos"] = can + np.array([0.03, 0.0, 0.01])
    action = teacher.act()
    assert action[0] < -0.3 and action[2] > 0.0
    env.close()


def test_square_teacher_drives_from_reset_and_labels_without_history() -> None:
    env = make_env("square")
    episode = run_expert_episode(env, make_expert(env, reference="teacher"), seed=0)
    assert episode.attrs["success"]
    teacher = _teacher_until_it_closes(env, seed=0)
    state = env.get_state()
    fresh = make_expert(env, reference="teacher").act()
    assert np.array_equal(teacher.act(), fresh) and fresh[6] > 0  # at the handle, open: close it
    # The plan expert at the same state in its lift phase (as after 15 steps of closing) heads up
    plan = make_expert(env)
    plan.goto("lift")
    env.set_state(state)
    assert plan.act()[2] > 0.5
    # 4 cm above the handle, centred and turned: the teacher comes down
    handle = teacher.grasp_point(env)
    env._obs["robot0_eef_pos"] = handle + np.array([0.0, 0.0, 0.04])
    assert teacher.act()[2] < -0.3 and teacher.phase == "descend"
    env.close()


def test_a_task_without_a_teacher_says_so() -> None:
    from olaf.errors import OlafError

    env = make_env("threading")
    with pytest.raises(OlafError, match="no Markov teacher"):
        make_expert(env, reference="teacher")
    with pytest.raises(OlafError, match="unknown reference"):
        make_expert(env, reference="oracle")
    env.close()
