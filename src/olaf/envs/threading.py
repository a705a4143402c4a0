"""Threading: grasp a needle by its handle and pass its tip through the ring on a tripod."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from olaf.envs import geometry
from olaf.envs.base import PretrainDefaults, TaskEnv, cm, deg
from olaf.envs.expert import CLOSE, OPEN, ScriptedExpert
from olaf.envs.tabletop import TabletopTask

RING_INNER_RADIUS = 0.020
THREADED_DEPTH = 0.015  # how far past the ring's plane the tip must be


class ThreadingScene(TabletopTask):
    fixture_file = "tripod.xml"
    object_file = "needle.xml"
    fixture_pos = (0.12, 0.12)
    object_x_range = (-0.14, -0.06)
    object_y_range = (-0.16, -0.04)
    object_yaw_range = (-math.pi / 3, math.pi / 3)
    object_z_offset = 0.012


class Threading(TaskEnv):
    name = "threading"
    robosuite_env = "Threading"
    default_horizon = 500
    stages = ("approach", "grasp", "lift", "align", "thread")
    description = (
        "In this task, the robot must pick up a needle by its handle and pass the needle's tip "
        "through the ring on top of a tripod. The ring faces forward, so the needle must point "
        "forward, level with the ring."
    )

    object_noun = "needle"
    landmark_aliases = {"needle": "handle", "needle's handle": "handle", "tip": "needle tip", "tripod": "ring",
                        "hole": "ring"}
    pretrain = PretrainDefaults(
        demos=15, noise=0.2, jitter=0.005,
        failures="37% success (30 rollouts, seed 0). Most failures hold the needle near the ring but "
                 "never line it up (ended in align: too high or low, or pointing past the ring); some "
                 "miss the handle.",
    )
    hold_opening = (19, 33)
    stage_goals = {
        "approach": ("handle", "get above the needle's handle"),
        "grasp": ("handle", "grab the handle"),
        "lift": ("ring", "lift the needle to the ring's height"),
        "align": ("ring", "line the needle up with the ring"),
        "thread": ("ring", "push the needle through the ring"),
    }

    def _build(self, kwargs: dict[str, Any]) -> Any:
        return ThreadingScene(success_fn=lambda: self.threaded(), **kwargs)

    def stage_descriptions(self) -> list[str]:
        return [
            "Approach: move the open gripper above the needle's handle, turned along the needle.",
            "Grasp: lower the gripper onto the handle and close it.",
            "Lift: lift the needle up to the height of the ring.",
            "Align: point the needle forward at the ring, its tip just in front of it.",
            "Thread: push the needle's tip through the ring.",
        ]

    @property
    def handle_pos(self) -> np.ndarray:
        return self.sim_site_pos("movable_grip")

    @property
    def tip_pos(self) -> np.ndarray:
        return self.sim_site_pos("movable_tip")

    @property
    def ring_pos(self) -> np.ndarray:
        return self.sim_site_pos("fixture_ring_center")

    @property
    def needle_mat(self) -> np.ndarray:
        return np.array(self.env.sim.data.body_xmat[self.env.movable_body_id]).reshape(3, 3)

    @property
    def needle_yaw(self) -> float:
        return geometry.yaw_of(self.needle_mat)

    @property
    def needle_dir(self) -> np.ndarray:
        return self.needle_mat[:, 0].copy()

    @property
    def grasp_object(self) -> Any:
        return self.env.movable

    @property
    def object_pos(self) -> np.ndarray:
        return np.array(self.env.sim.data.body_xpos[self.env.movable_body_id])

    @property
    def grasp_pos(self) -> np.ndarray:
        return self.handle_pos

    def ring_crossing(self) -> tuple[float, float]:
        """(depth of the tip past the ring plane, distance from the ring centre where the
        needle's axis crosses that plane); the ring's axis is world +x."""
        tip, direction, ring = self.tip_pos, self.needle_dir, self.ring_pos
        depth = tip[0] - ring[0]
        if direction[0] < 1e-3:
            return depth, math.inf
        crossing = tip - direction * (depth / direction[0])
        return depth, float(np.linalg.norm((crossing - ring)[1:]))

    def threaded(self) -> bool:
        depth, miss = self.ring_crossing()
        return depth > THREADED_DEPTH and miss < RING_INNER_RADIUS

    def stage(self) -> str:
        if self.threaded():
            return "thread"
        if self.holding():
            depth, miss = self.ring_crossing()
            if self.object_pos[2] < self.env.table_offset[2] + 0.05:
                return "lift"
            return "thread" if depth > -0.03 and miss < RING_INNER_RADIUS else "align"
        eef, handle = self.eef_pos, self.handle_pos
        if np.linalg.norm((eef - handle)[:2]) < 0.02 and eef[2] - handle[2] < 0.05:
            return "grasp"
        return "approach"

    def textual_state(self) -> dict[str, list[int]]:
        state = super().textual_state()
        state["Handle Position"] = cm(self.handle_pos)
        state["Needle Angles"] = deg(geometry.mat_to_euler_xyz(self.needle_mat))
        state["Needle Tip Position"] = cm(self.tip_pos)
        state["Ring Position"] = cm(self.ring_pos)
        state["Gripper Opening"] = [int(round(self.gripper_opening * 1000))]
        return state


class ThreadingExpert(ScriptedExpert):
    """Grasp the handle along the needle, lift to ring height, point forward, push through."""

    phases_by_stage = {
        "approach": ("approach", "descend"),
        "grasp": ("descend", "close", "lift", "approach"),
        "lift": ("lift", "align", "close"),
        "align": ("align", "thread", "lift"),
        "thread": ("thread", "align"),
    }

    def first_phase(self) -> str:
        return "approach"

    def needle_goal(self, env: Threading, tip_goal: np.ndarray) -> tuple[np.ndarray, float]:
        """Gripper pose that puts the needle's tip at ``tip_goal`` pointing along +x."""
        turn = -geometry.wrap_angle(env.needle_yaw)
        offset = geometry.rot_z(turn) @ (env.eef_pos - env.tip_pos)
        return tip_goal + offset, geometry.yaw_of(env.eef_mat) + turn

    def policy(self) -> np.ndarray:
        env: Threading = self.env  # type: ignore[assignment]
        handle, ring = env.handle_pos, env.ring_pos
        if self.phase == "approach":
            yaw = self.nearest_yaw(env.needle_yaw, symmetry=2)
            self.memory["yaw"] = yaw
            goal = handle + [0, 0, 0.08]
            if self.near(goal, 0.012) and self.yaw_error(yaw) < 0.05:
                self.goto("descend")
            return self.servo(goal, yaw, OPEN)
        if self.phase == "descend":
            goal = handle + [0, 0, 0.002]
            if self.near(goal, 0.008) or self.phase_steps > 40:
                self.goto("close")
            yaw = self.memory.setdefault("yaw", self.nearest_yaw(env.needle_yaw, symmetry=2))
            return self.servo(goal, yaw, OPEN, max_speed=0.6)
        if self.phase == "close":
            if self.phase_steps >= 15:
                self.goto("lift")
            yaw = self.memory.setdefault("yaw", self.nearest_yaw(env.needle_yaw, symmetry=2))
            return self.servo(handle + [0, 0, 0.002], yaw, CLOSE, jitter=False)
        if self.phase == "lift":
            if not env.holding() and self.phase_steps > 10:
                self.goto("approach")
            elif env.tip_pos[2] > ring[2] - 0.01:
                self.goto("align")
            return self.servo(np.array([handle[0], handle[1], ring[2] + 0.03]), None, CLOSE, jitter=False)
        if self.phase == "align":
            goal, yaw = self.needle_goal(env, ring + [-0.035, 0.0, 0.0])
            if not env.holding():
                self.goto("approach")
            elif np.linalg.norm(env.tip_pos - (ring + [-0.035, 0, 0])) < 0.006 and abs(
                    geometry.wrap_angle(env.needle_yaw)) < 0.04:
                self.goto("thread")
            return self.servo(goal, yaw, CLOSE, max_speed=0.7, max_turn=0.3, jitter=False)
        if self.phase == "thread":
            goal, yaw = self.needle_goal(env, ring + [0.04, 0.0, 0.0])
            if not env.holding():
                self.goto("approach")
            return self.servo(goal, yaw, CLOSE, max_speed=0.4, max_turn=0.3, jitter=False)
        return self.servo(env.eef_pos, None, CLOSE, jitter=False)
