from __future__ import annotations

import numpy as np
import pytest

from olaf.envs import TASKS, make_env, make_expert
from olaf.envs.base import ACTION_DIM, LOW_DIM_KEYS, cm, deg
from olaf.errors import OlafError

ALL_TASKS = ["can", "square", "threading", "coffee"]


def test_registry_lists_the_four_tasks_and_rejects_unknown_names() -> None:
    assert TASKS.names() == sorted(ALL_TASKS)
    with pytest.raises(OlafError, match="unknown task 'cup'.*can, coffee, square, threading"):
        make_env("cup")


def _rollout(task: str, seed: int, steps: int) -> tuple[list[np.ndarray], list[dict[str, np.ndarray]]]:
    env = make_env(task)
    expert = make_expert(env)
    obs = env.reset(seed=seed)
    expert.reset(seed=seed)
    states, observations = [env.get_state()], [obs]
    for _ in range(steps):
        result = env.step(expert.act())
        states.append(env.get_state())
        observations.append(result.obs)
    env.close()
    return states, observations


@pytest.mark.parametrize("task", ALL_TASKS)
def test_same_seed_gives_the_same_trajectory(task: str) -> None:
    states_a, obs_a = _rollout(task, seed=7, steps=25)
    states_b, obs_b = _rollout(task, seed=7, steps=25)
    states_c, _ = _rollout(task, seed=8, steps=0)
    for a, b in zip(states_a, states_b):
        np.testing.assert_array_equal(a[1:], b[1:])
    for a, b in zip(obs_a, obs_b):
        for key in LOW_DIM_KEYS:
            np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(states_a[0][1:], states_c[0][1:]), "different seeds should differ"


@pytest.mark.parametrize("task", ALL_TASKS)
def test_task_interface(task: str) -> None:
    env = make_env(task)
    obs = env.reset(seed=0)
    assert set(obs) == set(LOW_DIM_KEYS)
    assert obs["robot0_eef_pos"].shape == (3,) and obs["object"].ndim == 1
    assert env.stage() == env.stages[0]
    result = env.step(np.zeros(ACTION_DIM))
    assert result.stage in env.stages and not result.success
    text = env.task_text()
    assert "stages" in text and all(str(i) + "." in text for i in range(1, len(env.stages) + 1))
    lines = env.state_text().splitlines()
    assert lines[0].startswith("Robot Position: [") and len(lines) >= 4
    for values in env.textual_state().values():
        assert all(isinstance(v, int) for v in values)
    assert env.env_args()["env_type"] == 1 and env.env_args()["env_kwargs"]["horizon"] == env.horizon
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(ACTION_DIM, np.nan))
    env.close()


def test_text_state_never_wraps() -> None:
    # The paper's code casts to int8, which wraps past 1.27 m; ours stays exact.
    assert cm(np.array([1.5, -2.0, 0.973])) == [150, -200, 97]
    assert deg(np.array([np.pi / 2, -np.pi / 4, 3 * np.pi])) == [90, -45, -180]


def test_set_state_restores_observations() -> None:
    env = make_env("can")
    env.reset(seed=3)
    for _ in range(5):
        env.step(np.array([0.3, 0, 0, 0, 0, 0, -1]))
    state, obs = env.get_state(), {k: v.copy() for k, v in env.obs.items()}
    for _ in range(5):
        env.step(np.array([0, 0.5, 0, 0, 0, 0, 1]))
    restored = env.set_state(state)
    # robosuite samples observables a few physics substeps before the step ends: within 1 mm.
    np.testing.assert_allclose(restored["robot0_eef_pos"], obs["robot0_eef_pos"], atol=1e-3)
    with pytest.raises(OlafError, match="shape"):
        env.set_state(state[:-1])
    env.close()


def test_camera_observations_are_upright_84x84() -> None:
    env = make_env("can", cameras=True)
    obs = env.reset(seed=0)
    for key in ("agentview_image", "robot0_eye_in_hand_image"):
        assert obs[key].shape == (84, 84, 3) and obs[key].dtype == np.uint8
        assert obs[key].std() > 5, f"{key} looks blank"
    # robosuite's offscreen renders come bottom row first; ours are their vertical flip.
    image = env.obs["agentview_image"].astype(float).mean(axis=2)
    flipped = env.env._get_observations(force_update=True)["agentview_image"].astype(float).mean(axis=2)
    np.testing.assert_array_equal(image, flipped[::-1])
    env.close()


def test_two_camera_envs_in_one_process_render_their_own_scenes() -> None:
    first = make_env("can", cameras=True)
    alone = first.reset(seed=0)["agentview_image"].copy()
    second = make_env("square", cameras=True)
    second.reset(seed=0)
    again = first.reset(seed=0)["agentview_image"]
    np.testing.assert_array_equal(alone, again)
    assert not np.array_equal(again, second.obs["agentview_image"])
    first.close()
    second.close()


@pytest.mark.parametrize("task", ALL_TASKS)
def test_every_stage_has_words_for_corrections(task: str) -> None:
    cls = TASKS.load(task)
    assert set(cls.stage_goals) == set(cls.stages)
    assert all(obj and purpose for obj, purpose in cls.stage_goals.values())
    assert cls.object_noun


@pytest.mark.parametrize("task", ["can", "square", "threading", "coffee"])
def test_is_grasping_is_robosuites_check_grasp(task: str) -> None:
    """olaf's vectorised grasp check says what robosuite's ``_check_grasp`` says, at every step of
    an expert episode (approach, grasp, carry, release) and of random flailing."""
    env = make_env(task)
    expert = make_expert(env)
    env.reset(seed=0)
    answers = []
    rng = np.random.default_rng(0)
    for t in range(240):
        action = expert.act() if t < 200 else rng.uniform(-1, 1, size=7)
        env.step(action)
        ours = env.is_grasping(env.grasp_object)
        theirs = bool(env.env._check_grasp(gripper=env.env.robots[0].gripper, object_geoms=env.grasp_object))
        assert ours == theirs, f"step {t}"
        answers.append(ours)
    assert any(answers) and not all(answers)  # both answers were exercised
    env.close()
