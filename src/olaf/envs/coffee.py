"""Coffee: grasp a pod, insert it into the machine's pod holder and close the hinged lid."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from olaf.envs.base import PretrainDefaults, TaskEnv, cm, deg
from olaf.envs.expert import CLOSE, OPEN, ScriptedExpert
from olaf.envs.tabletop import TabletopTask

LID_OPEN_ANGLE = 1.75  # radians (about 100 degrees: leaning back past upright)
LID_CLOSED_BELOW = 0.1  # radians
LID_LENGTH = 0.068
POD_HALF_HEIGHT = 0.02
RIM_HEIGHT = 0.11  # above the machine's base


class CoffeeScene(TabletopTask):
    fixture_file = "coffee_machine.xml"
    object_file = "pod.xml"
    fixture_pos = (0.06, 0.1)
    object_x_range = (-0.16, -0.08)
    object_y_range = (-0.16, -0.06)
    object_yaw_range = None
    object_z_offset = 0.02

    def _setup_references(self) -> None:
        super()._setup_references()
        self.hinge_qpos_addr = self.sim.model.get_joint_qpos_addr("fixture_hinge")

    def open_lid(self) -> None:
        self.sim.data.qpos[self.hinge_qpos_addr] = LID_OPEN_ANGLE
        self.sim.forward()

    def lid_angle(self) -> float:
        return float(self.sim.data.qpos[self.hinge_qpos_addr])

    def fixture_features(self) -> np.ndarray:
        return np.concatenate([self.sim.data.body_xpos[self.fixture_body_id], [self.lid_angle()]])


class Coffee(TaskEnv):
    name = "coffee"
    robosuite_env = "Coffee"
    default_horizon = 450
    stages = ("approach", "grasp", "lift", "insert", "close_lid")
    description = (
        "In this task, the robot must pick up a coffee pod, insert it into the pod holder of the "
        "coffee machine, and close the machine's lid. The lid is hinged at the back of the holder "
        "and starts open."
    )

    object_noun = "pod"
    landmark_aliases = {"holder": "pod holder", "lid": "lid tip", "machine": "pod holder",
                        "coffee machine": "pod holder", "capsule": "pod"}
    pretrain = PretrainDefaults(
        demos=20, noise=0.1, jitter=0.0,
        failures="60% success (30 rollouts, seed 0). Most failures bring the pod to the machine but "
                 "miss the holder or drop it beside it (ended in insert); a few leave the lid open.",
    )
    hold_opening = (27, 44)
    stage_goals = {
        "approach": ("pod", "get above the pod"),
        "grasp": ("pod", "grab the pod"),
        "lift": ("pod holder", "lift the pod"),
        "insert": ("pod holder", "put the pod in the holder"),
        "close_lid": ("lid", "close the lid"),
    }

    def _build(self, kwargs: dict[str, Any]) -> Any:
        scene = CoffeeScene(success_fn=lambda: self.brewing_ready(), **kwargs)
        scene.reset_hook = scene.open_lid
        scene.open_lid()
        return scene

    def stage_descriptions(self) -> list[str]:
        return [
            "Approach: move the open gripper above the pod.",
            "Grasp: lower the gripper around the top of the pod and close it.",
            "Lift: lift the pod off the table.",
            "Insert: carry the pod above the pod holder and drop it in.",
            "Close lid: push the lid down over the holder until it is closed.",
        ]

    @property
    def pod_pos(self) -> np.ndarray:
        return np.array(self.env.sim.data.body_xpos[self.env.movable_body_id])

    @property
    def holder_pos(self) -> np.ndarray:
        return self.sim_site_pos("fixture_holder_center")

    @property
    def hinge_pos(self) -> np.ndarray:
        return self.sim_body_pos("fixture_lid")

    @property
    def lid_tip_pos(self) -> np.ndarray:
        return self.sim_site_pos("fixture_lid_tip")

    @property
    def lid_angle(self) -> float:
        return self.env.lid_angle()

    @property
    def grasp_object(self) -> Any:
        return self.env.movable

    @property
    def object_pos(self) -> np.ndarray:
        return self.pod_pos

    @property
    def grasp_pos(self) -> np.ndarray:
        return self.pod_pos + [0.0, 0.0, POD_HALF_HEIGHT - 0.012]

    def pod_in_holder(self) -> bool:
        pod, holder = self.pod_pos, self.holder_pos
        return bool(np.linalg.norm((pod - holder)[:2]) < 0.012 and pod[2] < holder[2] + 0.035)

    def brewing_ready(self) -> bool:
        return self.pod_in_holder() and self.lid_angle < LID_CLOSED_BELOW

    def stage(self) -> str:
        if self.pod_in_holder():
            return "close_lid"
        pod, holder = self.pod_pos, self.holder_pos
        if self.holding():
            if pod[2] < self.env.table_offset[2] + 0.04:
                return "lift"
            return "insert"
        if np.linalg.norm((pod - holder)[:2]) < 0.03:
            return "insert"
        eef = self.eef_pos
        if np.linalg.norm((eef - pod)[:2]) < 0.02 and eef[2] - pod[2] < 0.06:
            return "grasp"
        return "approach"

    def textual_state(self) -> dict[str, list[int]]:
        state = super().textual_state()
        state["Pod Position"] = cm(self.pod_pos)
        state["Pod Holder Position"] = cm(self.holder_pos)
        state["Lid Angle"] = deg(np.array([self.lid_angle]))
        state["Lid Tip Position"] = cm(self.lid_tip_pos)
        state["Gripper Opening"] = [int(round(self.gripper_opening * 1000))]
        return state


class CoffeeExpert(ScriptedExpert):
    """Grasp the pod's top, drop it into the holder, then sweep the lid shut from behind."""

    phases_by_stage = {
        "approach": ("approach", "descend"),
        "grasp": ("descend", "close", "lift", "approach"),
        "lift": ("lift", "carry", "close"),
        "insert": ("carry", "lower", "release", "rise", "lift"),
        "close_lid": ("rise", "reach_lid", "push_lid", "release"),
    }

    def first_phase(self) -> str:
        return "approach"

    def lid_contact(self, env: Coffee, angle: float, standoff: float) -> np.ndarray:
        """A point just outside the lid's upper face, near its tip, with the lid at ``angle``."""
        along = np.array([-math.cos(angle), 0.0, math.sin(angle)])
        outward = np.array([math.sin(angle), 0.0, math.cos(angle)])
        return env.hinge_pos + 0.8 * LID_LENGTH * along + standoff * outward

    def policy(self) -> np.ndarray:
        env: Coffee = self.env  # type: ignore[assignment]
        pod, holder = env.pod_pos, env.holder_pos
        yaw = self.nearest_yaw(0.0, symmetry=4)
        grasp = pod + [0, 0, POD_HALF_HEIGHT - 0.012]
        if self.phase == "approach":
            goal = grasp + [0, 0, 0.08]
            if self.near(goal, 0.012) and self.yaw_error(yaw) < 0.1:
                self.goto("descend")
            return self.servo(goal, yaw, OPEN)
        if self.phase == "descend":
            if self.near(grasp, 0.008) or self.phase_steps > 40:
                self.goto("close")
            return self.servo(grasp, yaw, OPEN, max_speed=0.6)
        if self.phase == "close":
            if self.phase_steps >= 12:
                self.goto("lift")
            return self.servo(grasp, yaw, CLOSE, jitter=False)
        carry_z = holder[2] + 0.12
        if self.phase == "lift":
            if not env.holding() and self.phase_steps > 10:
                self.goto("approach")
            elif env.eef_pos[2] > carry_z - 0.02:
                self.goto("carry")
            return self.servo(np.array([pod[0], pod[1], carry_z]), yaw, CLOSE, jitter=False)
        if self.phase == "carry":
            offset = env.eef_pos - pod
            goal = np.array([holder[0] + offset[0], holder[1] + offset[1], carry_z])
            if not env.holding():
                self.goto("approach")
            elif np.linalg.norm((pod - holder)[:2]) < 0.004:
                self.goto("lower")
            return self.servo(goal, yaw, CLOSE, max_speed=0.8, jitter=False)
        if self.phase == "lower":
            offset = env.eef_pos - pod
            # Pod bottom 8 mm above the rim, then let go.
            drop_z = holder[2] + (RIM_HEIGHT - 0.065) + 0.008 + POD_HALF_HEIGHT
            goal = np.array([holder[0] + offset[0], holder[1] + offset[1], drop_z + offset[2]])
            if pod[2] < drop_z + 0.004 or self.phase_steps > 60:
                self.goto("release")
            return self.servo(goal, yaw, CLOSE, max_speed=0.4, jitter=False)
        if self.phase == "release":
            if self.phase_steps >= 8:
                self.goto("rise")
            return self.servo(env.eef_pos, yaw, OPEN, jitter=False)
        if self.phase == "rise":
            goal = self.lid_contact(env, env.lid_angle, 0.02) + [0, 0, 0.05]
            if self.near(goal, 0.015):
                self.goto("reach_lid")
            return self.servo(goal, yaw, CLOSE, jitter=False)
        if self.phase == "reach_lid":
            goal = self.lid_contact(env, env.lid_angle, 0.015)
            if self.near(goal, 0.01):
                self.goto("push_lid")
            return self.servo(goal, yaw, CLOSE, max_speed=0.6, jitter=False)
        target = max(env.lid_angle - 0.3, -0.05)
        goal = self.lid_contact(env, target, 0.008)
        return self.servo(goal, yaw, CLOSE, max_speed=0.6, jitter=False)
