from __future__ import annotations

import numpy as np
import pytest

from olaf.data.interactions import label_episode
from olaf.envs import make_env, make_expert
from olaf.envs.expert import ScriptedExpert
from olaf.interact import run_interaction_episode
from olaf.users import phrases
from olaf.users.human import TELEOP_SPEED
from olaf.users.simulated import KeyboardOperator, SimulatedUser, SimulatedUserConfig


class ExpertActor:
    """A scripted expert in the robot's seat (the runner interface the interaction loop drives)."""

    def __init__(self, expert: ScriptedExpert) -> None:
        self.expert = expert

    def reset(self, seed: int) -> None:
        self.expert.reset(seed)

    def check_obs(self, obs: dict[str, np.ndarray]) -> None:
        return None

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return self.expert.act()


@pytest.mark.parametrize("task", ["can", "square", "threading", "coffee"])
def test_no_stop_for_an_expert_that_succeeds(task: str) -> None:
    env = make_env(task)
    actor = ExpertActor(make_expert(env))
    user = SimulatedUser(SimulatedUserConfig(feedback="long"))
    for seed in range(3):
        episode = run_interaction_episode(env, actor, user, seed=seed)
        assert episode.attrs["success"], f"{task} seed {seed}: expert failed"
        assert episode.attrs["stops"] == 0, episode.tables["corrections"]["text"]
    env.close()


def test_auto_reference_is_the_teacher_where_a_task_has_a_checked_one() -> None:
    from olaf.envs import CHECKED_TEACHERS, TEACHERS
    from olaf.envs.can import CanTeacher

    assert set(CHECKED_TEACHERS) <= set(TEACHERS) and "square" in TEACHERS and "square" not in CHECKED_TEACHERS
    # Square's teacher exists but failed its check: auto keeps the plan there
    for task, teacher in (("can", CanTeacher), ("square", None), ("threading", None)):
        env = make_env(task)
        user = SimulatedUser(SimulatedUserConfig(reference="auto"))
        user.reset(env, seed=0)
        assert type(user.shadow) is teacher if teacher else not type(user.shadow).__name__.endswith("Teacher")
        env.close()


def test_no_stop_for_the_teacher_under_a_teacher_referenced_user() -> None:
    env = make_env("can")
    actor = ExpertActor(make_expert(env, reference="teacher"))
    user = SimulatedUser(SimulatedUserConfig(feedback="long", reference="teacher"))
    for seed in range(3):
        episode = run_interaction_episode(env, actor, user, seed=seed)
        assert episode.attrs["success"] and episode.attrs["stops"] == 0, episode.tables["corrections"]["text"]
    env.close()


class DriftingExpert(ExpertActor):
    """The expert, but from step 15 it also drifts hard to the robot's right (-y)."""

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        action = super().act(obs)
        self.t = getattr(self, "t", 0) + 1
        if self.t > 15:
            action[1] = -1.0
        return action

    def reset(self, seed: int) -> None:
        super().reset(seed)
        self.t = 0


@pytest.mark.parametrize(("seed", "reference"), [(0, "plan"), (1, "plan"), (2, "plan"), (0, "teacher")])
def test_drift_is_stopped_within_the_reaction_delay_and_named(seed: int, reference: str) -> None:
    env = make_env("can")
    config = SimulatedUserConfig(feedback="long", delay_steps=(20, 40), reference=reference)
    episode = run_interaction_episode(env, DriftingExpert(make_expert(env)), SimulatedUser(config), seed=seed)
    table = episode.tables["corrections"]
    assert len(table["step"]) == 1, "the user should stop the drifting robot once"
    step, onset, delay = int(table["step"][0]), int(table["onset"][0]), int(table["delay"][0])
    assert 15 < onset <= 15 + 15, "the drift should be noticed within a few steps"
    assert 20 <= delay <= 40 and step == onset + delay
    assert len(episode) == step, "without intervention the episode ends at the stop"
    assert table["mistake"][0] in ("lateral_drift", "moving_away")
    assert "to your left" in table["text"][0], table["text"][0]
    assert '"axis": "y", "sign": 1' in table["intent"][0]
    env.close()


def test_short_feedback_is_object_centric_and_seeded() -> None:
    env = make_env("can")
    texts = []
    for _ in range(2):
        user = SimulatedUser(SimulatedUserConfig(feedback="short"))
        episode = run_interaction_episode(env, DriftingExpert(make_expert(env)), user, seed=4)
        texts.append(str(episode.tables["corrections"]["text"][0]))
    assert texts[0] == texts[1]
    assert "can" in texts[0] and "left" not in texts[0]
    env.close()


def test_intervention_hands_control_back() -> None:
    env = make_env("can")
    user = SimulatedUser(SimulatedUserConfig(feedback="long", intervene=True, intervention_steps=(30, 30)))
    episode = run_interaction_episode(env, DriftingExpert(make_expert(env)), user, seed=0, max_stops=2)
    modes = episode.action_modes
    first = int(np.argmax(modes == 1))
    assert first == int(episode.tables["corrections"]["step"][0])
    assert np.all(modes[first:first + 30] == 1)
    assert len(modes) > first + 30 and modes[first + 30] == 0, "the robot should be back in control"
    labels = episode.extras["intv_labels"]
    assert np.all(labels[first - 15:first] == -10) and np.all(labels[first:first + 30] == 1)
    env.close()


def test_keyboard_operator_drives_with_keys_a_reaction_time_late() -> None:
    config = SimulatedUserConfig(key_lag_steps=5, key_hold_steps=6, key_error_rate=0.0)
    operator = KeyboardOperator(config, np.random.default_rng(0))
    # the reference asks for backward + a little up + a turn, then (from step 3 on) left and close
    first = np.array([-0.8, 0.1, 0.5, 0.0, 0.0, 0.6, -1.0])
    later = np.array([0.0, 0.9, 0.0, 0.0, 0.0, 0.0, 1.0])
    actions = [operator.act(first if t < 3 else later) for t in range(14)]
    keys = {0: -TELEOP_SPEED, 2: TELEOP_SPEED, 5: TELEOP_SPEED}  # y (0.1) is under half of x: no key
    for t in range(6):  # the first press: what it saw at step 0, held 6 steps
        np.testing.assert_array_equal(actions[t][:6], [keys.get(i, 0.0) for i in range(6)])
        assert actions[t][6] == -1.0
    # step 6 decides from step 1 (5 steps ago): still the first reference; step 12 from step 7
    np.testing.assert_array_equal(actions[6], actions[0])
    np.testing.assert_array_equal(actions[12], [0, TELEOP_SPEED, 0, 0, 0, 0, 1.0])
    for action in actions:  # keys: nothing between no key and a key's speed
        assert set(np.abs(action[:6])) <= {0.0, TELEOP_SPEED}
    wrong = KeyboardOperator(SimulatedUserConfig(key_error_rate=1.0), np.random.default_rng(0))
    assert wrong.act(first)[0] == TELEOP_SPEED  # its main key the opposite way


def test_a_keyboard_intervener_takes_over_with_key_actions() -> None:
    env = make_env("can")
    config = SimulatedUserConfig(feedback="long", intervene=True, intervention_steps=(30, 30), intervener="keyboard")
    episode = run_interaction_episode(env, DriftingExpert(make_expert(env)), SimulatedUser(config), seed=0,
                                      max_stops=2)
    modes = episode.action_modes
    first = int(np.argmax(modes == 1))
    assert np.all(modes[first:first + 30] == 1) and modes[first + 30] == 0
    driven = episode.actions[first:first + 30]
    assert set(np.round(np.abs(driven[:, :6]), 6).ravel()) <= {0.0, TELEOP_SPEED}
    assert np.abs(driven[:, :3]).sum() > 0  # it did press keys
    env.close()


def test_labels_at_the_episode_edges() -> None:
    modes = np.zeros(8, dtype=np.int8)
    np.testing.assert_array_equal(label_episode(modes, [5], k=15), [-10] * 5 + [0] * 3)
    modes = np.array([0] * 20 + [1] * 5 + [0] * 5, dtype=np.int8)
    labels = label_episode(modes, [20, 28], k=4)
    np.testing.assert_array_equal(labels[16:20], [-10] * 4)
    np.testing.assert_array_equal(labels[20:25], [1] * 5)
    np.testing.assert_array_equal(labels[25:28], [-10] * 3)  # intervention steps keep their label
    assert labels[15] == 0 and labels[29] == 0


def test_every_situation_has_at_least_ten_phrasings() -> None:
    for book in (phrases.LONG, phrases.SHORT):
        for family, templates in book.items():
            assert len(set(templates)) >= 10, family
    assert set(phrases.FAMILY.values()) <= set(phrases.LONG) & set(phrases.SHORT)


def test_user_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="feedback"):
        SimulatedUserConfig(feedback="medium")
    with pytest.raises(ValueError, match="delay_steps"):
        SimulatedUserConfig(delay_steps=(40, 20))
    with pytest.raises(ValueError, match="reference must be one of"):
        SimulatedUserConfig(reference="expert")
    with pytest.raises(ValueError, match="intervener must be one of"):
        SimulatedUserConfig(intervener="person")
    with pytest.raises(ValueError, match="key_hold_steps must be >= 1"):
        SimulatedUserConfig(key_hold_steps=0)
    with pytest.raises(ValueError, match="key_error_rate"):
        SimulatedUserConfig(key_error_rate=2.0)


def test_vague_and_wrong_corrections_at_set_rates() -> None:
    env = make_env("can")
    vague = SimulatedUser(SimulatedUserConfig(feedback="long", vague_rate=1.0))
    table = run_interaction_episode(env, DriftingExpert(make_expert(env)), vague, seed=0).tables["corrections"]
    assert table["text"][0] in phrases.VAGUE and '"vague": true' in table["intent"][0]
    wrong = SimulatedUser(SimulatedUserConfig(feedback="long", wrong_rate=1.0))
    table = run_interaction_episode(env, DriftingExpert(make_expert(env)), wrong, seed=0).tables["corrections"]
    assert "to your right" in table["text"][0], table["text"][0]  # the truth is left
    assert '"axis": "y", "sign": 1' in table["intent"][0] and '"wrong": true' in table["intent"][0]
    env.close()
