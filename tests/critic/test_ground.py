"""The grounded relabel rule: a direction points the named way from an off-plan state, "toward X"
moves toward X from each window step, and the rule reads nothing the state text does not carry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from olaf.critic.ground import SPEED, YAW_SPEED, grounded_action
from olaf.critic.intent import Intent
from olaf.critic.scene import Scene, parse_state_text, scene_from_state, text_only_scene
from olaf.data.hdf5 import iter_episodes
from olaf.envs import make_env
from olaf.relabel import RelabelConfig, relabel


def _scene(robot, can=(3, -15, 84)):
    text = (f"Robot Position: [{robot[0]} {robot[1]} {robot[2]}]\nRobot Angles: [0 0 10]\n"
            f"Can Position: [{can[0]} {can[1]} {can[2]}]\nTarget Position: [16 36 80]\nGripper Opening: [71]")
    return scene_from_state(parse_state_text(text), {"bin": "target"}, stage="approach", stage_target="can",
                            stage_purpose="get above the can")


ORIGINAL = np.array([0.3, -0.5, 0.2, 0.0, 0.0, 0.1, -1.0])  # an off-plan action: drifting right


@pytest.mark.parametrize("motion,axis,sign", [("left", 1, 1), ("right", 1, -1), ("up", 2, 1), ("down", 2, -1),
                                              ("forward", 0, 1), ("backward", 0, -1)])
def test_a_direction_points_the_named_way_from_an_off_plan_state(motion: str, axis: int, sign: int) -> None:
    anchor, end = _scene((2, -25, 89)), _scene((8, -33, 97))
    here = _scene((6, -30, 95))  # the mistake went on: forward, right and up of where it began
    action = grounded_action(Intent("keep", motion), here, anchor, ORIGINAL, other="hold", end=end)
    assert sign * action[axis] > 0.1  # the named way, whatever the policy was doing
    for k in {0, 1, 2} - {axis}:  # the other axes servo back to where the window began
        start, now = anchor.robot_pos[k], here.robot_pos[k]
        assert action[k] * (start - now) >= 0
    assert action[6] == -1.0  # keep: the policy's gripper


def test_a_direction_never_pushes_against_its_sense_past_its_goal() -> None:
    anchor = end = _scene((2, -25, 89))
    past = _scene((2, -5, 89))  # 20 cm to the left of where it stopped: past any goal "left" sets
    assert grounded_action(Intent("keep", "left"), past, anchor, ORIGINAL, end=end)[1] == 0.0


def test_toward_moves_toward_the_object_from_each_step() -> None:
    anchor = _scene((2, -25, 89))
    for robot in ((2, -25, 89), (-6, -10, 92), (10, -20, 95)):
        here = _scene(robot)
        action = grounded_action(Intent("keep", "toward", "can"), here, anchor, ORIGINAL)
        offset = here.landmarks["can"] - here.robot_pos
        assert np.dot(action[:2], offset[:2]) > 0 and np.linalg.norm(action[:3]) <= SPEED + 1e-9
    over = _scene((3, -15, 99))  # over the can, above the hover height: straight down
    action = grounded_action(Intent("keep", "toward", "can"), over, anchor, ORIGINAL)
    assert action[2] < 0 and abs(action[0]) < 0.2 and abs(action[1]) < 0.2


def test_the_gripper_follows_the_intent() -> None:
    scene = _scene((2, -25, 89))
    assert grounded_action(Intent("close", "none"), scene, scene, ORIGINAL)[6] == 1.0
    assert grounded_action(Intent("open", "up"), scene, scene, ORIGINAL)[6] == -1.0


def test_the_scene_gripper_closes_where_the_text_shows_the_robot_at_the_object() -> None:
    closing = ORIGINAL.copy()
    closing[6] = 1.0  # the policy closes, far from the can
    far, at = _scene((2, -25, 89)), _scene((3, -15, 86))  # at: on the can sideways, 2 cm above its position
    assert grounded_action(Intent("keep", "left"), far, far, closing, gripper="scene")[6] == -1.0
    assert grounded_action(Intent("keep", "left"), far, far, closing, gripper="keep")[6] == 1.0
    assert grounded_action(Intent("keep", "down"), at, at, ORIGINAL, gripper="scene")[6] == 1.0
    held = _scene((3, -15, 95))
    held.holding = True
    assert grounded_action(Intent("keep", "up"), held, held, ORIGINAL, gripper="scene")[6] == 1.0
    assert grounded_action(Intent("open", "up"), held, held, ORIGINAL, gripper="scene")[6] == -1.0  # words win
    with pytest.raises(ValueError, match="gripper must be one of"):
        grounded_action(Intent("keep", "up"), held, held, ORIGINAL, gripper="teacher")


def _square(robot_yaw: float, handle_yaw: float, holding: bool = False, robot=(2, -25, 95),
            stage: tuple[str, str, str] = ("approach", "handle", "get above the nut's handle")) -> Scene:
    text = (f"Robot Position: [{robot[0]} {robot[1]} {robot[2]}]\nRobot Angles: [0 0 {robot_yaw}]\n"
            f"Handle Position: [-4 10 83]\nHandle Angles: [0 0 {handle_yaw}]\nNut Position: [-8 10 83]\n"
            "Peg Position: [22 10 85]\nGripper Opening: [71]")
    return scene_from_state(parse_state_text(text), {"rod": "peg"}, stage=stage[0], stage_target=stage[1],
                            stage_purpose=stage[2], holding=holding)


def test_the_aligned_gripper_closes_at_the_object_once_turned_onto_its_angle() -> None:
    grasp = ("grasp", "handle", "grab the handle")
    for robot_yaw, closes in ((40, True), (42, True), (221, True), (37, False), (10, False), (-135, False)):
        here = _square(robot_yaw, 40, robot=(-4, 10, 84), stage=grasp)  # on the handle, 1 cm above it
        action = grounded_action(Intent("keep", "none"), here, here, ORIGINAL, gripper="aligned")
        assert action[6] == (1.0 if closes else -1.0), robot_yaw  # 221: one degree off, turned a half turn
        assert grounded_action(Intent("keep", "none"), here, here, ORIGINAL, gripper="scene")[6] == 1.0
    turning = _square(10, 40, robot=(-4, 10, 84), stage=grasp)
    assert grounded_action(Intent("close", "none"), turning, turning, ORIGINAL, gripper="aligned")[6] == 1.0  # words
    held = _square(10, 40, holding=True, robot=(-4, 10, 84), stage=grasp)  # holding: closed whatever the angle
    assert grounded_action(Intent("keep", "up"), held, held, ORIGINAL, gripper="aligned")[6] == 1.0
    # a stage object the text gives no angle (the peg; the handle has one): aligned is scene
    at_peg = _square(10, 40, robot=(22, 10, 86), stage=("insert", "peg", "put the nut on the peg"))
    for gripper in ("scene", "aligned"):
        assert grounded_action(Intent("keep", "none"), at_peg, at_peg, ORIGINAL, gripper=gripper)[6] == 1.0
    can = _scene((3, -15, 86))  # Can's text gives no angle at all
    assert grounded_action(Intent("keep", "down"), can, can, ORIGINAL, gripper="aligned")[6] == 1.0


def test_the_object_yaw_turns_toward_the_stage_objects_angle_in_the_text() -> None:
    original = ORIGINAL.copy()  # the policy turns +0.1, whatever the handle's angle
    for robot, handle, sense in ((10, 40, 1), (10, -20, -1), (80, -80, 1), (-30, 120, -1)):  # 180-degree symmetry
        here = _square(robot, handle)
        for intent in (Intent("keep", "left"), Intent("keep", "toward", "handle"), Intent("keep", "none")):
            action = grounded_action(intent, here, here, original, other="object", yaw="object")
            assert sense * action[5] > 0.4, (robot, handle, intent)  # >= 20 degrees away: about full speed
            assert grounded_action(intent, here, here, original, other="object")[5] == original[5]  # keep
    near = grounded_action(Intent("keep", "none"), _square(10, 15), _square(10, 15), original, yaw="object")
    assert 0.2 < near[5] < 0.3  # 5 degrees away: the demos' proportional range (5 / YAW_FULL_DEG)
    held = _square(10, 60, holding=True)  # holding: the text says nothing of the angle to carry it at
    assert grounded_action(Intent("keep", "up"), held, held, original, yaw="object")[5] == original[5]
    can = _scene((2, -25, 89))  # no angle in the text: the policy's yaw stays
    assert grounded_action(Intent("keep", "left"), can, can, original, yaw="object")[5] == original[5]
    cw = grounded_action(Intent("keep", "rotate_cw"), _square(10, 60), _square(10, 60), original, yaw="object")
    assert cw[5] < 0  # words that name the turn win
    far = _square(10, 50)  # 40 degrees from the handle: the words ask to turn toward it
    assert grounded_action(Intent("keep", "rotate", "handle"), far, far, original, yaw="keep")[5] == YAW_SPEED
    assert grounded_action(Intent("keep", "rotate", "handle"), far, far, original, yaw="object")[5] == 1.0
    aligned = _square(10, 10)
    assert grounded_action(Intent("keep", "rotate", "handle"), aligned, aligned, original, yaw="object")[5] == 0.0
    with pytest.raises(ValueError, match="yaw must be one of"):
        grounded_action(Intent("keep", "up"), held, held, original, yaw="teacher")


@pytest.mark.parametrize("task,name", [("threading", "needle"), ("square", "handle")])
def test_the_text_gives_the_turn_the_plan_makes_before_grasping(task: str, name: str) -> None:
    """The object yaw reads the angle a task's plan turns onto before it grasps: from the state text
    alone, the yaw error has the sign of the plan's own first turn, wherever it turns."""
    from olaf.critic.intent import yaw_error
    from olaf.envs import make_expert

    env = make_env(task)
    turns = 0
    try:
        for seed in range(8):
            env.reset(seed=2000 + seed)
            error = yaw_error(text_only_scene(task, env.state_text()), name)
            action = make_expert(env, seed=seed).policy()  # the plan's approach, from the simulator
            if abs(error) >= 3.0:
                assert np.sign(action[5]) == np.sign(error), (task, seed, error, action[5])
                turns += 1
    finally:
        env.close()
    assert turns >= 5  # most resets leave the gripper off the object's angle


# ("scene", "object") on Can runs the yaw setting's code path but never turns (Can's text gives no
# angle); that the yaw and the aligned gripper read only the scene is by construction
# (olaf.critic.intent.yaw_error reads only the Scene)
@pytest.mark.parametrize("gripper,yaw,hold", [("keep", "keep", "any"), ("scene", "keep", "any"),
                                              ("scene", "object", "any"), ("scene", "object", "task")])
def test_grounded_relabels_read_only_the_state_text(can_interactions: Path, tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch, gripper: str, yaw: str,
                                                    hold: str) -> None:
    """Relabels from scenes rebuilt from each step's state text alone equal the pipeline's, and the
    pipeline's grounding step never asks the simulator for its stage or a reference expert."""
    import json

    import olaf.critic.scene as scene_module
    import olaf.relabel as relabel_module

    real, real_scene = relabel_module._grounded, scene_module.text_only_scene
    holds = set()  # the hold each text scene was read with

    def guarded(env, episode, steps, decisions, *settings):
        def refuse(*args, **kwargs):
            raise AssertionError("the grounded rule asked the simulator for what the text does not carry")
        # instance attributes shadow the methods while it grounds
        env.stage = env.expert_action = env.holding = env.is_grasping = refuse
        try:
            return real(env, episode, steps, decisions, *settings)
        finally:
            del env.stage, env.expert_action, env.holding, env.is_grasping

    def scene_read(task, text, hold_setting=scene_module.DEFAULT_HOLD):
        holds.add(hold_setting)
        return real_scene(task, text, hold_setting)

    monkeypatch.setattr(relabel_module, "_grounded", guarded)
    monkeypatch.setattr(scene_module, "text_only_scene", scene_read)
    out = tmp_path / "grounded.hdf5"
    summary = relabel(can_interactions, out, RelabelConfig(critic="oracle", rule="grounded", gripper=gripper,
                                                           yaw=yaw, hold=hold), progress=False, cache_dir=None)
    monkeypatch.undo()
    assert summary.stops >= 1 and summary.relabeled_steps > 0
    assert holds == {hold}  # the setting reaches every scene the rule reads
    env = make_env("can")
    checked = 0
    try:
        for _, episode in iter_episodes(out):
            status = episode.extras["relabel_status"]
            steps = np.flatnonzero(status == 1)
            if not len(steps):
                continue
            table = episode.tables["relabels"]
            for stop, intent in zip(table["step"], table["intent"], strict=True):
                window = [int(i) for i in steps if stop - 15 <= i < stop]
                if not window:
                    continue
                texts = {}
                for i in window:
                    env.set_state(episode.states[i])
                    texts[i] = env.state_text()
                anchor = text_only_scene("can", texts[window[0]], hold)
                end = text_only_scene("can", texts[window[-1]], hold)
                for i in window:
                    scene = text_only_scene("can", texts[i], hold)
                    again = grounded_action(Intent(**json.loads(intent)), scene, anchor,
                                            episode.extras["relabel_original_actions"][i], end=end,
                                            gripper=gripper, yaw=yaw)
                    assert np.allclose(again, episode.actions[i])
                    checked += 1
    finally:
        env.close()
    assert checked > 0


def test_the_object_yaw_leaves_a_task_without_angles_in_its_text_as_it_was(can_interactions: Path,
                                                                           tmp_path: Path) -> None:
    """Can's state text gives no object an angle: the yaw setting, and the aligned gripper, relabel its
    windows exactly as before, so Can's grounded results stand for the rule with either too."""
    actions = {}
    for gripper, yaw in (("scene", "keep"), ("scene", "object"), ("aligned", "object")):
        out = tmp_path / f"{gripper}_{yaw}.hdf5"
        relabel(can_interactions, out, RelabelConfig(critic="oracle", rule="grounded", other="object",
                                                     gripper=gripper, yaw=yaw), progress=False, cache_dir=None)
        actions[gripper, yaw] = {name: e.actions for name, e in iter_episodes(out)}
    kept = actions["scene", "keep"]
    for other in (actions["scene", "object"], actions["aligned", "object"]):  # nor the aligned gripper
        assert kept.keys() == other.keys()
        for name, mine in kept.items():
            assert np.array_equal(mine, other[name]), name


def test_the_grounded_rule_needs_a_reader() -> None:
    from olaf.errors import OlafError

    with pytest.raises(OlafError, match="grounds a reader's intent"):
        RelabelConfig(critic="openai", rule="grounded")
    with pytest.raises(OlafError, match="unknown relabel rule"):
        RelabelConfig(rule="magic")
    assert RelabelConfig(critic="oracle", rule="grounded").key() == "oracle_onedim_original_basic_s0.2_grounded"
    scene = RelabelConfig(critic="oracle", rule="grounded", other="object", gripper="scene")
    assert scene.key() == "oracle_onedim_original_basic_s0.2_grounded_otherobject_gripscene"
    with pytest.raises(OlafError, match="unknown setting gripper 'teacher'.*known: keep, scene, aligned"):
        RelabelConfig(rule="grounded", gripper="teacher")
    turned = RelabelConfig(critic="oracle", rule="grounded", other="object", gripper="scene", yaw="object")
    assert turned.key() == "oracle_onedim_original_basic_s0.2_grounded_otherobject_gripscene_yawobject"
    with pytest.raises(OlafError, match="unknown setting yaw 'teacher'.*known: keep, object"):
        RelabelConfig(rule="grounded", yaw="teacher")
    with pytest.raises(OlafError, match="yaw 'object' is a setting of the grounded rule; rule 'paper'"):
        RelabelConfig(yaw="object")
    with pytest.raises(OlafError, match="gripper 'aligned' is a setting of the grounded rule; rule 'teacher'"):
        RelabelConfig(rule="teacher", gripper="aligned")
    aligned = RelabelConfig(critic="oracle", rule="grounded", other="object", gripper="aligned", yaw="object")
    assert aligned.key() == "oracle_onedim_original_basic_s0.2_grounded_otherobject_gripaligned_yawobject"
    banded = RelabelConfig(critic="oracle", rule="grounded", other="object", gripper="scene", yaw="object",
                           hold="task")
    assert banded.key() == "oracle_onedim_original_basic_s0.2_grounded_otherobject_gripscene_yawobject_holdtask"
    with pytest.raises(OlafError, match="unknown setting hold 'tight'.*known: any, task"):
        RelabelConfig(rule="grounded", hold="tight")
    with pytest.raises(OlafError, match="hold 'task' is a setting of the grounded rule; rule 'paper'"):
        RelabelConfig(hold="task")


def test_the_teacher_rule_gives_the_reference_experts_actions_on_the_window(can_interactions: Path,
                                                                             tmp_path: Path) -> None:
    out = tmp_path / "teacher.hdf5"
    summary = relabel(can_interactions, out, RelabelConfig(critic="oracle", rule="teacher"), progress=False,
                      cache_dir=None)
    assert summary.relabeled_steps > 0 and summary.failed_stops == 0
    for _, episode in iter_episodes(out):
        changed = episode.extras["relabel_status"] == 1
        assert np.all(np.abs(episode.actions[changed]) <= 1.0)
        moved = np.abs(episode.actions[changed] - episode.extras["relabel_original_actions"][changed]).max(initial=0)
        assert not changed.any() or moved > 0


def test_the_read_back_says_the_relabel_of_the_rule_that_will_give_it() -> None:
    from olaf.critic.readback import Reader, describe_grounded
    from olaf.relabel import CHOSEN_GROUNDED

    env = make_env("can")
    try:
        env.reset(seed=7)
        action = np.zeros(7)
        paper = Reader("keyword").read(env, "Go to your left.", action)
        assert paper.ok and paper.move.startswith("+y (left) by 0.2"), paper
        grounded = Reader("keyword", grounded=CHOSEN_GROUNDED).read(env, "Go to your left.", action)
        here = grounded.move.split("here: ")[1]
        assert grounded.ok and "(grounded rule)" in grounded.move and "left " in here and "right" not in here, grounded
        assert here.endswith("gripper open")  # far from the can: the scene gripper stays open
        assert describe_grounded(None, 15).startswith("nothing: the state text gives nothing")
    finally:
        env.close()
