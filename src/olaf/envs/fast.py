"""A faithful fast path for stepping our robosuite tasks: the same physics, less Python.

robosuite's ``env.step`` runs, for each of its 25 physics substeps, the composite controller
(``robot.control``: OSC_POSE for the arm, the simple grip controller for the gripper), then
``_update_observables``. Almost all of a step's time is that Python (6.6 ms of a 1.6 ms physics
step here). :class:`FastStepper` computes the same numbers with far less of it:

- the policy step (the first substep, where goals are set and robosuite's history buffers are
  pushed) is robosuite's own ``_pre_action``, unchanged;
- the other substeps compute the OSC torques with exactly robosuite's operations in robosuite's
  order (its numba-compiled operational-space functions themselves), in one compiled call per
  substep that gathers the state from MuJoCo's arrays and writes the clipped torques and the
  gripper's command (constant between policy steps) into ``ctrl``; one ``mj_jacSite`` per site
  instead of one per quantity;
- observables are advanced with one shared timer and robosuite's ``_update_observables`` is
  called only on the substeps where it samples or resets (with no delay or corruption, every
  other substep only adds to a timer).

Anything it does not support (another controller, an interpolator, delayed observables, a
viewer) is refused up front with the reason, so a caller can fall back to ``env.step``.
``tests/envs/test_fast.py`` checks states, observations and rewards against stock robosuite.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numba
import numpy as np
from robosuite.utils.control_utils import nullspace_torques, opspace_matrices, orientation_error

from olaf.errors import OlafError

_clip = np.core.umath.clip  # the ufunc behind np.clip, without its wrapper


class FastPathUnsupported(OlafError):
    """The environment uses something the fast path does not compute (it says what)."""


class FastStepper:
    """``step(action)`` returns what ``env.step(action)`` returns, leaving the same state behind."""

    def __init__(self, env: Any) -> None:
        from robosuite.controllers.parts.arm.osc import OperationalSpaceController
        from robosuite.controllers.parts.gripper.simple_grip import SimpleGripController
        from robosuite.robots.fixed_base_robot import FixedBaseRobot

        def require(ok: bool, what: str) -> None:
            if not ok:
                raise FastPathUnsupported(f"the fast step path does not support {what}; build the task with fast=False")

        self.env = env
        require(env.lite_physics, "lite_physics=False")
        require(env.viewer is None and not env.has_renderer, "an on-screen viewer")
        require(len(env.robots) == 1 and type(env.robots[0]) is FixedBaseRobot, "anything but one fixed-base robot")
        robot = env.robots[0]
        self.robot = robot
        composite = robot.composite_controller
        require(type(composite).__name__ == "CompositeController" and composite.name == "BASIC",
                f"the {composite.name} composite controller")
        require(list(composite.arms) == ["right"], "more than one arm")
        self.parts = [(name, robot._ref_actuators_indexes_dict[name]) for name in composite.part_controllers
                      if robot._enabled_parts.get(name, False)]
        arm = composite.part_controllers["right"]
        gripper = composite.part_controllers.get("right_gripper")
        require(type(arm) is OperationalSpaceController, f"arm controller {type(arm).__name__}")
        require(arm.interpolator_pos is None and arm.interpolator_ori is None, "an arm interpolator")
        require(arm.input_ref_frame == "base" and arm.impedance_mode == "fixed" and arm.uncoupling,
                "OSC settings other than base frame, fixed impedance, decoupled")
        require(arm.num_ref_sites == 1, "several reference sites")
        require(gripper is None or (type(gripper) is SimpleGripController and gripper.interpolator is None
                                    and gripper.use_action_scaling), "this gripper controller")
        require({name for name, _ in self.parts} <= {"right", "right_gripper"}, "other enabled parts")
        sim = env.sim
        self.m, self.d = sim.model._model, sim.data._data
        self.ref_site = sim.model.site_name2id(arm.ref_name)
        self.center_site = sim.model.site_name2id(f"{arm.naming_prefix}{arm.part_name}_center")
        nv = self.m.nv
        self.jacp, self.jacr = np.zeros((3, nv)), np.zeros((3, nv))
        self.center_jacp, self.center_jacr = np.zeros((3, nv)), np.zeros((3, nv))
        self.full_mass = np.ndarray(shape=(nv, nv), dtype=np.float64, order="C")
        ctrlrange = self.m.actuator_ctrlrange
        self.limits = {name: (ctrlrange[idx, 0], ctrlrange[idx, 1]) for name, idx in self.parts}
        self.substeps = int(env.control_timestep / env.model_timestep)
        d = self.d
        self.site_xpos, self.site_xmat, self.qpos, self.qvel = d.site_xpos, d.site_xmat, d.qpos, d.qvel
        self.qfrc_bias, self.qM = d.qfrc_bias, d.qM
        indexes = dict(self.parts)
        self.arm_idx = np.asarray(indexes["right"], dtype=np.int64)
        self.gripper_idx = np.asarray(indexes.get("right_gripper", []), dtype=np.int64)
        self.no_index, self.no_value = np.zeros(0, dtype=np.int64), np.zeros(0)

    # ----- one control step -----
    def step(self, action: np.ndarray) -> tuple[Any, float, bool, dict]:
        env = self.env
        if env.done:
            raise ValueError("executing action in terminated episode")
        # robosuite builds new controllers (and may rebuild observables) on reset: look them up each step
        controllers = env.robots[0].composite_controller.part_controllers
        self.arm, self.gripper = controllers["right"], controllers.get("right_gripper")
        self.observables = [o for o in env._observables.values() if o.is_enabled()]
        if self.gripper is not None:  # SimpleGripController's output scaling, from its actuator range
            ctrl_range = np.stack([self.gripper.actuator_min, self.gripper.actuator_max], axis=-1)
            self.gripper_scale = (0.5 * (ctrl_range[:, 1] + ctrl_range[:, 0]),
                                  0.5 * (ctrl_range[:, 1] - ctrl_range[:, 0]))
        env.timestep += 1
        timer = self._shared_timer()
        for i in range(self.substeps):
            mujoco.mj_step1(self.m, self.d)
            if i == 0:
                env._pre_action(action, True)  # robosuite's own: goals, history buffers, first torques
                self._prepare_control()
            else:
                self._control()
            mujoco.mj_step2(self.m, self.d)
            timer = self._advance_observables(timer)
        self._store_timer(timer)
        env.cur_time += env.control_timestep
        reward, done, info = env._post_action(action)
        return env._get_observations(), reward, done, info

    # ----- the controllers, between policy steps -----
    def _prepare_control(self) -> None:
        """What stays fixed between policy steps: the arm's goal, gains and index arrays, and the
        gripper's clipped command (SimpleGripController's output depends only on its goal)."""
        arm, gripper = self.arm, self.gripper
        arm_args = (np.asarray(arm.qpos_index, dtype=np.int64), np.asarray(arm.qvel_index, dtype=np.int64),
                    np.asarray(arm.goal_pos, dtype=np.float64), np.asarray(arm.goal_ori, dtype=np.float64),
                    np.asarray(arm.kp, dtype=np.float64), np.asarray(arm.kd, dtype=np.float64),
                    np.asarray(arm.initial_joint, dtype=np.float64))
        self.gripper_ctrl = None
        if gripper is not None and gripper.goal_qvel is not None:
            bias, weight = self.gripper_scale
            low, high = self.limits["right_gripper"]
            self.gripper_ctrl = _clip(bias + weight * np.array(gripper.goal_qvel), low, high)
        d = self.d
        grip_idx, grip_ctrl = self.no_index, self.no_value
        if self.gripper_ctrl is not None:
            grip_idx, grip_ctrl = self.gripper_idx, np.asarray(self.gripper_ctrl, dtype=np.float64)
        low, high = self.limits["right"]
        # MuJoCo's arrays as numpy views of its memory, fetched once (the model and data outlive resets:
        # the tasks are built with hard_reset=False)
        self.substep_args = (self.site_xpos, self.site_xmat, self.ref_site, self.center_site, self.jacp, self.jacr,
                             self.center_jacp, self.center_jacr, self.qpos, self.qvel, self.full_mass, self.qfrc_bias,
                             *arm_args, d.ctrl, self.arm_idx, np.asarray(low, dtype=np.float64),
                             np.asarray(high, dtype=np.float64), grip_idx, grip_ctrl)

    def _control(self) -> None:
        """robosuite's ``robot.control(action, policy_step=False)`` for OSC_POSE + simple grip."""
        if self.gripper_ctrl is None and self.gripper is not None:  # no goal yet: robosuite's own sets a zero goal
            low, high = self.limits["right_gripper"]
            self.d.ctrl[self.gripper_idx] = _clip(self.gripper.run_controller(), low, high)
            self._prepare_control()
        m, d = self.m, self.d
        mujoco.mj_jacSite(m, d, self.jacp, self.jacr, self.ref_site)
        mujoco.mj_jacSite(m, d, self.center_jacp, self.center_jacr, self.center_site)
        mujoco.mj_fullM(m, self.full_mass, self.qM)
        _arm_substep(*self.substep_args)

    # ----- observables: one timer for all (same rate, no delay), robosuite's update where it samples -----
    def _shared_timer(self) -> tuple[float, bool, float, float] | None:
        obs = self.observables
        if not obs:
            return None
        first = obs[0]
        state = (first._time_since_last_sample, first._sampled, first._sampling_timestep, first._current_delay)
        for o in obs[1:]:
            if (o._time_since_last_sample, o._sampled, o._sampling_timestep, o._current_delay) != state:
                return None  # not in step with each other: robosuite's own update every substep
        return state

    def _advance_observables(self, timer: tuple[float, bool, float, float] | None):
        env = self.env
        if timer is None:
            env._update_observables()
            return None
        elapsed, sampled, period, delay = timer
        after = elapsed + env.model_timestep
        if (not sampled and period - delay >= after) or after >= period:
            self._store_timer(timer)
            env._update_observables()  # samples and/or resets, exactly as robosuite does
            return self._shared_timer()
        return after, sampled, period, delay

    def _store_timer(self, timer: tuple[float, bool, float, float] | None) -> None:
        if timer is not None:
            for o in self.observables:
                o._time_since_last_sample = timer[0]


@numba.njit(cache=True)
def _arm_substep(site_xpos, site_xmat, ref_site, center_site, jacp, jacr, center_jacp, center_jacr, qpos, qvel,
                 full_mass, qfrc_bias, qpos_index, qvel_index, goal_pos, goal_ori, kp, kd, initial_joint,
                 ctrl, arm_idx, low, high, grip_idx, grip_ctrl):
    """One substep of OSC_POSE: ``Controller.update`` (lite physics: no forward) and the arm's
    origin update gathered from MuJoCo's arrays in one compiled call (exact copies: indexing and
    ``np.dot`` as robosuite's), then :func:`_osc_kernel`. The arm controller's own attributes are
    left as the policy step set them; its ``new_update`` stays True, so robosuite recomputes them
    at the next policy step, as it does after its own substeps."""
    n = qvel_index.shape[0]
    ref_pos_vel = np.dot(jacp, qvel)
    ref_ori_vel = np.dot(jacr, qvel)
    origin_pos = site_xpos[center_site].copy()
    origin_ori = site_xmat[center_site].copy().reshape((3, 3))
    ref_pos = site_xpos[ref_site].copy()
    ref_ori_mat = site_xmat[ref_site].copy().reshape((3, 3))
    J_pos = np.empty((3, n))  # noqa: N806
    J_ori = np.empty((3, n))  # noqa: N806
    J_full = np.empty((6, n))  # noqa: N806
    mass_transposed = np.empty((n, n))  # robosuite's mass_matrix[idx, :][:, idx] is Fortran-ordered: so is ours
    joint_vel = np.empty(n)
    bias = np.empty(n)
    for j in range(n):
        col = qvel_index[j]
        for r in range(3):
            J_pos[r, j] = jacp[r, col]
            J_ori[r, j] = jacr[r, col]
            J_full[r, j] = jacp[r, col]
            J_full[3 + r, j] = jacr[r, col]
        for i in range(n):
            mass_transposed[j, i] = full_mass[qvel_index[i], col]
        joint_vel[j] = qvel[col]
        bias[j] = qfrc_bias[col]
    mass_matrix = mass_transposed.T
    joint_pos = np.empty(qpos_index.shape[0])
    for j in range(qpos_index.shape[0]):
        joint_pos[j] = qpos[qpos_index[j]]
    torques = _osc_kernel(origin_pos, origin_ori, goal_pos, goal_ori, ref_pos, ref_ori_mat, ref_pos_vel,
                          ref_ori_vel, center_jacp, center_jacr, qvel, kp, kd, mass_matrix, J_full, J_pos, J_ori,
                          bias, initial_joint, joint_pos, joint_vel)
    for j in range(arm_idx.shape[0]):  # np.clip: exact, NaN stays NaN
        ctrl[arm_idx[j]] = min(max(torques[j], low[j]), high[j]) if torques[j] == torques[j] else torques[j]
    for j in range(grip_idx.shape[0]):
        ctrl[grip_idx[j]] = grip_ctrl[j]


@numba.njit(cache=True)
def _osc_kernel(origin_pos, origin_ori, goal_pos, goal_ori, ref_pos, ref_ori_mat, ref_pos_vel, ref_ori_vel,
                center_jacp, center_jacr, qvel, kp, kd, mass_matrix, J_full, J_pos, J_ori, bias,  # noqa: N803
                initial_joint, joint_pos, joint_vel):
    """OperationalSpaceController.run_controller's arithmetic after its state update, compiled with
    numba as robosuite compiles the control utilities it calls (``opspace_matrices``,
    ``nullspace_torques``, ``orientation_error``): the same IEEE operations in the same order,
    ``np.dot`` through BLAS as numpy's; ``tests/envs/test_fast.py`` checks the result against
    robosuite's."""
    desired_world_pos = origin_pos + np.dot(origin_ori, goal_pos)
    ori_error = orientation_error(np.dot(origin_ori, goal_ori), ref_ori_mat)
    position_error = desired_world_pos - ref_pos
    vel_pos_error = -(ref_pos_vel - np.dot(center_jacp, qvel))
    desired_force = np.multiply(position_error, kp[0:3]) + np.multiply(vel_pos_error, kd[0:3])
    vel_ori_error = -(ref_ori_vel - np.dot(center_jacr, qvel))
    desired_torque = np.multiply(ori_error, kp[3:6]) + np.multiply(vel_ori_error, kd[3:6])
    _, lambda_pos, lambda_ori, nullspace_matrix = opspace_matrices(mass_matrix, J_full, J_pos, J_ori)
    decoupled_wrench = np.concatenate((np.dot(lambda_pos, desired_force), np.dot(lambda_ori, desired_torque)))
    torques = np.dot(J_full.T, decoupled_wrench) + bias
    torques += nullspace_torques(mass_matrix, nullspace_matrix, initial_joint, joint_pos, joint_vel)
    return torques
