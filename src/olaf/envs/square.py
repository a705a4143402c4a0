"""Square: grasp the square nut by its handle and fit it over the square peg."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from olaf.envs import geometry
from olaf.envs.base import PretrainDefaults, TaskEnv, cm, deg
from olaf.envs.expert import CLOSE, OPEN, MarkovTeacher, ScriptedExpert


class NutAssemblySquare(TaskEnv):
    name = "square"
    robosuite_env = "NutAssemblySquare"
    default_horizon = 400
    stages = ("approach", "grasp", "lift", "align", "insert")
    description = (
        "In this task, the robot must pick a square nut and place it on a rod. "
        "The nut has a handle to be grasped."
    )
    object_noun = "nut"
    landmark_aliases = {"nut's handle": "handle", "rod": "peg", "square nut": "nut", "post": "peg"}
    pretrain = PretrainDefaults(
        demos=80, noise=0.2, jitter=0.005,
        failures="33% success (30 rollouts, seed 0). Failures: never gets a grip on the handle "
                 "(approach), loses the nut while lifting it, or hovers over the peg misaligned (align).",
    )
    hold_opening = (27, 38)
    stage_goals = {
        "approach": ("handle", "get above the nut's handle"),
        "grasp": ("handle", "grab the handle"),
        "lift": ("peg", "lift the nut off the table"),
        "align": ("peg", "bring the nut over the peg"),
        "insert": ("peg", "put the nut down on the peg"),
    }
    nut_body = "SquareNut_main"

    def stage_descriptions(self) -> list[str]:
        return [
            "Approach: move the open gripper above the nut's handle, turned to match the handle.",
            "Grasp: lower the gripper onto the handle and close it.",
            "Lift: lift the nut off the table.",
            "Align: carry the nut above the peg and turn it to line up with the peg.",
            "Insert: lower the nut over the peg and open the gripper.",
        ]

    @property
    def table_z(self) -> float:
        return float(self.env.table_offset[2])

    @property
    def nut(self) -> Any:
        return self.env.nuts[0]

    @property
    def nut_pos(self) -> np.ndarray:
        return self.sim_body_pos(self.nut_body)

    @property
    def nut_yaw(self) -> float:
        return geometry.yaw_of(self.sim_body_mat(self.nut_body))

    @property
    def handle_pos(self) -> np.ndarray:
        return self.sim_site_pos("SquareNut_handle_site")

    @property
    def peg_pos(self) -> np.ndarray:
        return np.array(self.env.sim.data.body_xpos[self.env.peg1_body_id])

    @property
    def grasp_object(self) -> Any:
        return self.nut

    @property
    def object_pos(self) -> np.ndarray:
        return self.nut_pos

    @property
    def grasp_pos(self) -> np.ndarray:
        return self.handle_pos

    def nut_peg_yaw_error(self) -> float:
        """How far the nut is turned from fitting the peg (the fit repeats every 90 degrees)."""
        return abs(geometry.wrap_angle(self.nut_yaw, math.pi / 2))

    def stage(self) -> str:
        if self.is_success():
            return "insert"
        nut, peg = self.nut_pos, self.peg_pos
        if self.holding():
            if nut[2] < self.table_z + 0.03:
                return "lift"
            if np.linalg.norm((nut - peg)[:2]) < 0.02 and self.nut_peg_yaw_error() < 0.15:
                return "insert"
            return "align"
        eef, handle = self.eef_pos, self.handle_pos
        if np.linalg.norm((eef - handle)[:2]) < 0.02 and eef[2] - handle[2] < 0.05:
            return "grasp"
        return "approach"

    def textual_state(self) -> dict[str, list[int]]:
        state = super().textual_state()
        state["Handle Position"] = cm(self.handle_pos)
        state["Handle Angles"] = deg(np.array([0.0, 0.0, self.nut_yaw]))
        state["Nut Position"] = cm(self.nut_pos)
        state["Peg Position"] = cm(self.peg_pos)
        state["Gripper Opening"] = [int(round(self.gripper_opening * 1000))]
        return state


class SquareExpert(ScriptedExpert):
    """Turn across the handle, grasp it, lift, carry over the peg turned to fit, lower, open."""

    phases_by_stage = {
        "approach": ("approach", "descend"),
        "grasp": ("descend", "close", "lift", "approach"),
        "lift": ("lift", "align", "close"),
        "align": ("align", "lower", "lift"),
        "insert": ("lower", "release", "retreat", "align"),
    }

    carry_height = 0.97

    def first_phase(self) -> str:
        return "approach"

    def grasp_yaw(self, env: NutAssemblySquare) -> float:
        # The finger axis must cross the handle: the gripper's x axis points along the handle.
        along = env.handle_pos - env.nut_pos
        return self.nearest_yaw(math.atan2(along[1], along[0]), symmetry=2)

    def place_turn(self, env: NutAssemblySquare) -> float:
        """The nut turn (radians) that fits the peg with the handle toward the robot.

        Chosen once per carry: the smallest of the turns that fit and leave the gripper no
        further from the robot than the peg (beyond it the arm runs out of reach).
        """
        base = -geometry.wrap_angle(env.nut_yaw, math.pi / 2)
        offset = env.eef_pos - env.nut_pos
        gripper_yaw = geometry.yaw_of(env.eef_mat)
        candidates = [base + k * math.pi / 2 for k in range(-2, 3)]
        reachable = [t for t in candidates if abs(geometry.wrap_angle(gripper_yaw + t)) < 0.6 * math.pi]
        near = [t for t in reachable if (geometry.rot_z(t) @ offset)[0] < 0.02]
        return min(near or reachable or candidates, key=abs)

    def place_goal(self, env: NutAssemblySquare, height: float) -> tuple[np.ndarray, float]:
        """Gripper pose that puts the nut's centre above the peg, turned to fit it."""
        if "nut_yaw_goal" not in self.memory:
            self.memory["nut_yaw_goal"] = env.nut_yaw + self.place_turn(env)
        turn = -geometry.wrap_angle(env.nut_yaw - self.memory["nut_yaw_goal"], 2 * math.pi)
        gripper_yaw = geometry.yaw_of(env.eef_mat) + turn
        offset = geometry.rot_z(turn) @ (env.eef_pos - env.nut_pos)
        goal = env.peg_pos + offset
        goal[2] = height
        return goal, gripper_yaw

    def grasp_point(self, env: NutAssemblySquare) -> np.ndarray:
        """A point on the handle a little toward its free end, so the fingers clear the nut."""
        along = env.handle_pos - env.nut_pos
        along[2] = 0.0
        return env.handle_pos + 0.012 * along / max(np.linalg.norm(along), 1e-6)

    def policy(self) -> np.ndarray:
        env: NutAssemblySquare = self.env  # type: ignore[assignment]
        handle = self.grasp_point(env)
        if self.phase == "approach":
            yaw = self.grasp_yaw(env)
            self.memory["yaw"] = yaw
            goal = handle + [0, 0, 0.08]
            if self.near(goal, 0.012) and self.yaw_error(yaw) < 0.05:
                self.goto("descend")
            return self.servo(goal, yaw, OPEN)
        if self.phase == "descend":
            yaw = self.grasp_yaw(env)
            goal = handle + [0, 0, 0.003]
            if self.near(goal, 0.01) or self.phase_steps > 40:
                self.goto("close")
            return self.servo(goal, yaw, OPEN, max_speed=0.6)
        if self.phase == "close":
            if self.phase_steps >= 15:
                self.goto("lift")
            yaw = self.memory.setdefault("yaw", self.grasp_yaw(env))
            return self.servo(handle + [0, 0, 0.003], yaw, CLOSE, jitter=False)
        if self.phase == "lift":
            if not env.holding() and self.phase_steps > 10:
                self.goto("approach")
            elif env.eef_pos[2] > self.carry_height - 0.03:
                self.memory["nut_yaw_goal"] = env.nut_yaw + self.place_turn(env)
                self.goto("align")
            goal = np.array([handle[0], handle[1], self.carry_height])
            return self.servo(goal, None, CLOSE, jitter=False)
        if self.phase == "align":
            goal, yaw = self.place_goal(env, self.carry_height)
            if not env.holding():
                self.goto("approach")
            elif (np.linalg.norm((env.nut_pos - env.peg_pos)[:2]) < 0.006
                  and env.nut_peg_yaw_error() < 0.05):
                self.goto("lower")
            return self.servo(goal, yaw, CLOSE, max_speed=0.8, max_turn=0.3, jitter=False)
        if self.phase == "lower":
            goal, yaw = self.place_goal(env, env.table_z + 0.06)
            goal[2] = env.eef_pos[2] + (env.table_z + 0.02 - env.nut_pos[2])
            if env.nut_pos[2] < env.table_z + 0.035 or self.phase_steps > 80:
                self.goto("release")
            return self.servo(goal, yaw, CLOSE, max_speed=0.5, max_turn=0.3, jitter=False)
        if self.phase == "release":
            if self.phase_steps >= 6:
                self.goto("retreat")
            return self.servo(env.eef_pos, None, OPEN, jitter=False)
        return self.servo(env.eef_pos + [0, 0, 0.05], None, OPEN, jitter=False)


class SquareTeacher(MarkovTeacher, SquareExpert):
    """The same waypoints as :class:`SquareExpert`, chosen from the state alone (a Markov teacher).

    As :class:`olaf.envs.can.CanTeacher` is to the Can plan: the phase is read off the scene at
    every step (holding the nut or not; where the gripper is relative to the handle; where the
    nut is relative to the peg, and how far it is turned from fitting), and the action servos
    straight toward the next waypoint that makes sense from there, without the plan's history
    (its once-per-carry turn goal, its timed closing and lowering).

    It drives well (10/10 from reset) but does not yet pass the soundness check Can's teacher
    passes: BC retrained on its labels of every robot step falls below BC (benchmarks/RESULTS.md,
    four versions), so ``reference="auto"`` does not use it (``olaf.envs.CHECKED_TEACHERS``).
    """

    hover = 0.08  # metres above the handle where a far gripper travels
    funnel = 0.03  # horizontal distance (m) over which the height falls from hover to grasp height
    grasp_height = 0.003
    aligned = 0.01  # horizontal error (m) within which the gripper may close on the handle
    low = 0.015  # height above the handle (m) within which the gripper may close
    closed_empty = 0.01  # finger gap (m) below which a closed gripper holds nothing
    turn_ok = 0.3  # gripper yaw error (rad) within which it may go down onto the handle and close
    # (benchmarks/pretrain/square_grasp_yaw.py: the teacher grasps and places 8/8 with its yaw target off by
    # up to 0.35 rad, 3/8 at 0.5)
    far_from_peg = 0.05  # nut-peg horizontal distance (m) beyond which a low nut is lifted straight up
    hold_height = 0.04  # height above the handle (m) a wrongly turned gripper stays at while it turns
    firm_grip = 0.04  # finger gap (m) below which a grip on the handle is firm enough to lift (closing
    # fingers touch the handle at ~0.05-0.07 m: the plan closes for 15 steps before lifting)

    def policy(self) -> np.ndarray:
        env: NutAssemblySquare = self.env  # type: ignore[assignment]
        nut, peg, eef = env.nut_pos, env.peg_pos, env.eef_pos
        if env.is_success():
            return self._phase("retreat", self.servo(eef + [0, 0, 0.05], None, OPEN, jitter=False))
        if env.holding() and (env.gripper_opening < self.firm_grip or nut[2] > env.table_z + 0.03):
            to_peg = float(np.linalg.norm((nut - peg)[:2]))
            lowering = eef[2] < self.carry_height - 0.02
            tol, turn_tol = (0.012, 0.1) if lowering else (0.006, 0.05)
            if to_peg < tol and env.nut_peg_yaw_error() < turn_tol:
                if nut[2] < env.table_z + 0.035:
                    return self._phase("release", self.servo(eef, None, OPEN, jitter=False))
                goal, yaw = self._place_goal(env, env.table_z + 0.06)
                goal[2] = eef[2] + (env.table_z + 0.02 - nut[2])
                return self._phase("lower", self.servo(goal, yaw, CLOSE, max_speed=0.5, max_turn=0.3, jitter=False))
            if lowering and to_peg > self.far_from_peg:  # off the table first, straight up
                handle = self.grasp_point(env)
                return self._phase("lift", self.servo([handle[0], handle[1], self.carry_height], None, CLOSE,
                                                      jitter=False))
            goal, yaw = self._place_goal(env, self.carry_height)
            return self._phase("align", self.servo(goal, yaw, CLOSE, max_speed=0.8, max_turn=0.3, jitter=False))
        handle = self.grasp_point(env)
        yaw = self.grasp_yaw(env)
        offset = float(np.linalg.norm((eef - handle)[:2]))
        height = eef[2] - handle[2]
        if offset < self.aligned and height < self.low and self.yaw_error(yaw) < self.turn_ok:
            if env.gripper_opening < self.closed_empty:  # closed on nothing: open where it is
                return self._phase("descend", self.servo(handle + [0, 0, self.grasp_height], yaw, OPEN, jitter=False))
            return self._phase("close", self.servo(handle + [0, 0, self.grasp_height], yaw, CLOSE, jitter=False))
        share = float(np.clip((offset - self.aligned) / self.funnel, 0.0, 1.0))
        goal = handle + [0, 0, self.grasp_height + share * (self.hover - self.grasp_height)]
        if self.yaw_error(yaw) > self.turn_ok:  # turned wrong: turn where it is, no lower (and no higher)
            goal[2] = max(goal[2], min(eef[2], handle[2] + self.hold_height))
        phase = "approach" if share > 0.5 else "descend"
        return self._phase(phase, self.servo(goal, yaw, OPEN, max_speed=1.0 if share > 0.5 else 0.6))

    def _place_goal(self, env: NutAssemblySquare, height: float) -> tuple[np.ndarray, float]:
        """The plan's place goal with the nut's turn chosen from the current state."""
        turn = self.place_turn(env)
        gripper_yaw = geometry.yaw_of(env.eef_mat) + turn
        goal = env.peg_pos + geometry.rot_z(turn) @ (env.eef_pos - env.nut_pos)
        goal[2] = height
        return goal, gripper_yaw
