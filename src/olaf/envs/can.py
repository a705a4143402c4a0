"""Pick Place Can: pick the can from the left bin and place it in its quadrant of the right bin."""

from __future__ import annotations

from typing import Any

import numpy as np

from olaf.envs import geometry
from olaf.envs.base import PretrainDefaults, TaskEnv, cm
from olaf.envs.expert import CLOSE, OPEN, MarkovTeacher, ScriptedExpert


class PickPlaceCan(TaskEnv):
    name = "can"
    robosuite_env = "PickPlaceCan"
    default_horizon = 300
    stages = ("approach", "grasp", "lift", "carry", "place")
    description = (
        "In this task, the robot must pick up a soda can from the bin in front of it and place it "
        "in the marked quadrant of the bin on its left."
    )
    object_noun = "can"
    landmark_aliases = {"other bin": "target", "bin": "target", "target bin": "target", "second bin": "target"}
    pretrain = PretrainDefaults(
        demos=20, noise=0.3, jitter=0.01,
        failures="37% success (30 rollouts, seed 0). Most failures never grasp the can: the gripper "
                 "hovers beside it, drifts sideways or comes down off-centre (ended in approach or "
                 "grasp); a few lose the can while lifting it.",
    )
    hold_opening = (28, 55)
    stage_goals = {
        "approach": ("can", "get above the can"),
        "grasp": ("can", "grab the can"),
        "lift": ("other bin", "lift the can out of the bin"),
        "carry": ("other bin", "bring the can over the other bin"),
        "place": ("other bin", "put the can down in the other bin"),
    }
    can_body = "Can_main"
    target_index = 3  # the can's quadrant in robosuite's bin2 placements

    def stage_descriptions(self) -> list[str]:
        return [
            "Approach: move the open gripper above the can.",
            "Grasp: lower the gripper around the can and close it.",
            "Lift: lift the can out of the bin.",
            "Carry: move the can above its quadrant of the target bin.",
            "Place: lower the can into the target bin and open the gripper.",
        ]

    @property
    def can_pos(self) -> np.ndarray:
        return self.sim_body_pos(self.can_body)

    @property
    def target_pos(self) -> np.ndarray:
        """A point well inside the can's quadrant that the arm reaches comfortably.

        The quadrant's centre is near the edge of the Panda's workspace, so we aim between
        the centre and the quadrant's inner corner.
        """
        centre = np.array(self.env.target_bin_placements[self.target_index])
        inner = np.array([self.env.bin2_pos[0], self.env.bin2_pos[1], centre[2]])
        return inner + 0.5 * (centre - inner) + [0.01, 0.02, 0.0]

    @property
    def grasp_object(self) -> Any:
        return self.env.objects[self.target_index]

    @property
    def object_pos(self) -> np.ndarray:
        return self.can_pos

    def stage(self) -> str:
        can, eef, target = self.can_pos, self.eef_pos, self.target_pos
        if self.is_success():
            return "place"
        if self.holding():
            lifted = can[2] > self.env.bin1_pos[2] + 0.12
            near_target = np.linalg.norm((can - target)[:2]) < 0.08
            if near_target:
                return "place"
            return "carry" if lifted else "lift"
        close_xy = np.linalg.norm((eef - can)[:2]) < 0.03
        return "grasp" if close_xy and eef[2] - can[2] < 0.06 else "approach"

    def textual_state(self) -> dict[str, list[int]]:
        state = super().textual_state()
        state["Can Position"] = cm(self.can_pos)
        state["Target Position"] = cm(self.target_pos)
        state["Gripper Opening"] = [int(round(self.gripper_opening * 1000))]
        return state


class CanExpert(ScriptedExpert):
    """Above the can, down, close, lift, carry above the target quadrant, lower, open, retreat."""

    phases_by_stage = {
        "approach": ("approach", "descend"),
        "grasp": ("descend", "close", "lift", "approach"),
        "lift": ("lift", "carry", "close"),
        "carry": ("carry", "lift", "lower"),
        "place": ("lower", "release", "retreat", "carry"),
    }

    carry_height = 1.0

    def first_phase(self) -> str:
        return "approach"

    def policy(self) -> np.ndarray:
        env: PickPlaceCan = self.env  # type: ignore[assignment]
        can, target = env.can_pos, env.target_pos
        yaw = self.nearest_yaw(0.0, symmetry=4)
        if self.phase == "approach":
            goal = can + [0, 0, 0.08]
            if self.near(goal, 0.015) and self.yaw_error(yaw) < 0.1:
                self.goto("descend")
            return self.servo(goal, yaw, OPEN)
        if self.phase == "descend":
            goal = can + [0, 0, 0.005]
            if self.near(goal, 0.012) or self.phase_steps > 40:
                self.goto("close")
            return self.servo(goal, yaw, OPEN, max_speed=0.6)
        if self.phase == "close":
            if self.phase_steps >= 8:
                self.goto("lift")
            return self.servo(can + [0, 0, 0.005], yaw, CLOSE, jitter=False)
        if self.phase == "lift":
            goal = np.array([can[0], can[1], self.carry_height])
            if not env.holding() and self.phase_steps > 10:
                self.goto("approach")
            elif env.eef_pos[2] > self.carry_height - 0.05:
                self.goto("carry")
            return self.servo(goal, yaw, CLOSE, jitter=False)
        if self.phase == "carry":
            goal = np.array([target[0], target[1], self.carry_height])
            if not env.holding():
                self.goto("approach")
            elif self.near(goal, 0.02, axes=slice(0, 2)):
                self.goto("lower")
            return self.servo(goal, yaw, CLOSE)
        if self.phase == "lower":
            goal = np.array([target[0], target[1], target[2] + 0.12])
            if self.near(goal, 0.02):
                self.goto("release")
            return self.servo(goal, yaw, CLOSE, max_speed=0.7)
        if self.phase == "release":
            if self.phase_steps >= 6:
                self.goto("retreat")
            return self.servo(env.eef_pos, yaw, OPEN, jitter=False)
        goal = np.array([target[0], target[1], self.carry_height + 0.05])
        return self.servo(goal, geometry.yaw_of(env.eef_mat), OPEN)


class CanTeacher(MarkovTeacher, CanExpert):
    """The same waypoints as :class:`CanExpert`, chosen from the state alone (a Markov teacher).

    The plan expert is a state machine: its action depends on the phase its own history put it
    in (a descent that timed out, eight steps of closing, ten of lifting before it notices the
    grasp failed), so along the robot's trajectory it labels the same state differently and,
    from off-plan states, mostly "up", back toward its hover point. This teacher reads the phase
    off the scene at every step (holding or not, where the gripper is relative to the can and
    the target, how open it is) and servos straight toward the next waypoint that makes sense
    from there: over the can it comes down at once, beside it low it rises only as much as the
    funnel above the can asks. It is what a labeler of arbitrary robot states should be; it
    keeps the phase names, so the simulated user and its detector read it as they read the plan.
    """

    hover = 0.08  # metres above the can's centre where a far gripper travels
    funnel = 0.035  # horizontal distance (m) over which the height falls from hover to grasp height
    grasp_height = 0.005
    aligned = 0.012  # horizontal error (m) within which the gripper may close
    low = 0.02  # height above the can's centre (m) within which the gripper may close
    closed_empty = 0.01  # finger gap (m) below which a closed gripper holds nothing
    drop_height = 0.12  # metres above the target where the can is let go
    near_target = 0.06  # horizontal distance (m) from the target within which a held can is lowered

    def policy(self) -> np.ndarray:
        env: PickPlaceCan = self.env  # type: ignore[assignment]
        can, target, eef = env.can_pos, env.target_pos, env.eef_pos
        yaw = self.nearest_yaw(0.0, symmetry=4)
        to_target = float(np.linalg.norm((eef - target)[:2]))
        drop = np.array([target[0], target[1], target[2] + self.drop_height])
        if env.holding():
            if to_target < 0.02 and eef[2] < drop[2] + 0.03:
                return self._phase("release", self.servo(eef, yaw, OPEN, jitter=False))
            if to_target < self.near_target:  # over the quadrant: down to the drop point, centring on the way
                return self._phase("lower", self.servo(drop, yaw, CLOSE, max_speed=0.7))
            if can[2] < env.env.bin1_pos[2] + 0.12:  # still in the first bin: straight up, clear of its walls
                return self._phase("lift", self.servo([eef[0], eef[1], self.carry_height], yaw, CLOSE, jitter=False))
            return self._phase("carry", self.servo([target[0], target[1], self.carry_height], yaw, CLOSE))
        if float(np.linalg.norm((can - target)[:2])) < self.near_target + 0.02 and can[2] < drop[2]:
            # let go over (or in) its quadrant: rise out of the way, as the plan's retreat does
            return self._phase("retreat", self.servo([target[0], target[1], self.carry_height + 0.05], yaw, OPEN))
        offset = float(np.linalg.norm((eef - can)[:2]))
        height = eef[2] - can[2]
        if offset < self.aligned and height < self.low:
            if env.gripper_opening < self.closed_empty:
                # closed on nothing: open where it is, then close again
                return self._phase("descend", self.servo(can + [0, 0, self.grasp_height], yaw, OPEN, jitter=False))
            return self._phase("close", self.servo(can + [0, 0, self.grasp_height], yaw, CLOSE, jitter=False))
        share = float(np.clip((offset - self.aligned) / self.funnel, 0.0, 1.0))
        if self.yaw_error(yaw) > 0.15:
            share = max(share, 0.5)  # turn before going all the way down
        goal = np.array([can[0], can[1], can[2] + self.grasp_height + share * (self.hover - self.grasp_height)])
        phase = "approach" if share > 0.5 else "descend"
        return self._phase(phase, self.servo(goal, yaw, OPEN, max_speed=1.0 if share > 0.5 else 0.6))
