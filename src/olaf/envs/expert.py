"""Scripted experts: state machines over privileged state that drive the OSC_POSE controller.

Each task's expert is a sequence of phases; a phase servos the end effector to a target pose
with a gripper command and moves on when its condition holds. A noise knob makes demos of chosen
quality: Gaussian noise on the arm action, and a per-phase random offset of the targets.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from olaf.envs import geometry
from olaf.envs.base import TaskEnv
from olaf.errors import ConfigError

POS_SCALE = 0.05  # metres asked for by a unit translation action
ROT_SCALE = 0.5  # radians asked for by a unit rotation action
OPEN, CLOSE = -1.0, 1.0


@dataclass
class ExpertConfig:
    """Demo quality: ``noise`` is the std of action noise (in action units) on the 6 arm dims;
    ``jitter`` the std in metres of a random offset added to each phase's target."""

    noise: float = 0.0
    jitter: float = 0.0
    gain: float = 1.5

    def __post_init__(self) -> None:
        if not 0.0 <= self.noise <= 1.0:
            raise ConfigError(f"noise must be in [0, 1], got {self.noise}")
        if not 0.0 <= self.jitter <= 0.05:
            raise ConfigError(f"jitter must be in [0, 0.05] metres, got {self.jitter}")
        if self.gain <= 0:
            raise ConfigError(f"gain must be > 0, got {self.gain}")


class ScriptedExpert(ABC):
    """Base class: subclasses implement :meth:`policy` using the helpers below.

    ``phases_by_stage`` maps each task stage to the phases that are consistent with it (the
    first is where to enter): :meth:`sync` uses it to take over from any state, for
    interventions and for simulated users' reference actions.
    """

    phases_by_stage: dict[str, tuple[str, ...]] = {}

    def __init__(self, env: TaskEnv, config: ExpertConfig | None = None, seed: int = 0) -> None:
        self.env = env
        self.config = config or ExpertConfig()
        self.rng = np.random.default_rng(seed)
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.phase = self.first_phase()
        self.phase_steps = 0
        self._offset = self._sample_offset()
        self.memory: dict[str, object] = {}
        self.target: np.ndarray | None = None  # where the last servo action was heading

    def first_phase(self) -> str:
        return "start"

    def sync(self) -> None:
        """Jump to the phase the task's current stage calls for, unless already in one."""
        phases = self.phases_by_stage.get(self.env.stage())
        if phases and self.phase not in phases:
            self.goto(phases[0])

    def goto(self, phase: str) -> None:
        self.phase = phase
        self.phase_steps = 0
        self._offset = self._sample_offset()

    def _sample_offset(self) -> np.ndarray:
        if self.config.jitter <= 0:
            return np.zeros(3)
        return self.rng.normal(0.0, self.config.jitter, size=3)

    def act(self) -> np.ndarray:
        """The expert's action for the env's current state."""
        action = self.policy()
        self.phase_steps += 1
        if self.config.noise > 0:
            action[:6] += self.rng.normal(0.0, self.config.noise, size=6)
        return np.clip(action, -1.0, 1.0)

    @abstractmethod
    def policy(self) -> np.ndarray:
        """The noise-free action for the current state; advances ``phase`` as it goes."""

    # ----- helpers -----
    def servo(
        self,
        target_pos: np.ndarray,
        target_yaw: float | None,
        grip: float,
        max_speed: float = 1.0,
        max_turn: float = 1.0,
        jitter: bool = True,
    ) -> np.ndarray:
        """Action that moves the end effector toward a top-down pose with the given yaw."""
        target = np.asarray(target_pos, dtype=np.float64) + (self._offset if jitter else 0.0)
        self.target = target
        delta = (target - self.env.eef_pos) / POS_SCALE * self.config.gain
        norm = np.linalg.norm(delta)
        if norm > max_speed:
            delta *= max_speed / norm
        current = self.env.eef_mat
        yaw = geometry.yaw_of(current) if target_yaw is None else target_yaw
        desired = geometry.rot_z(yaw) @ geometry.TOP_DOWN
        rotation = geometry.mat_to_axis_angle(desired @ current.T) / ROT_SCALE * self.config.gain
        rotation = np.clip(rotation, -max_turn, max_turn)
        return np.concatenate([delta, rotation, [grip]])

    def near(self, target_pos: np.ndarray, tol: float, axes: slice = slice(0, 3)) -> bool:
        target = np.asarray(target_pos) + self._offset
        return bool(np.linalg.norm((self.env.eef_pos - target)[axes]) < tol)

    def yaw_error(self, target_yaw: float) -> float:
        return abs(geometry.wrap_angle(geometry.yaw_of(self.env.eef_mat) - target_yaw))

    def nearest_yaw(self, yaw: float, symmetry: int) -> float:
        """The yaw equivalent to ``yaw`` under ``symmetry``-fold symmetry closest to the gripper's.

        The gripper itself is 2-fold symmetric, so any grasp yaw can be taken modulo pi as well.
        """
        period = 2 * math.pi / math.lcm(symmetry, 2)
        current = geometry.yaw_of(self.env.eef_mat)
        return current + geometry.wrap_angle(yaw - current, period)


class MarkovTeacher:
    """Mixin for a task expert that reads its phase off the state at every step (a Markov teacher:
    ``CanTeacher``, ``SquareTeacher``): nothing to sync, and :meth:`_phase` names the phase an
    action belongs to (restarting ``phase_steps`` when it changes) so the simulated user and its
    mistake detector read it as they read the plan's."""

    phase: str
    phase_steps: int

    def sync(self) -> None:
        """Nothing to do: the phase is read off the state at every step."""

    def _phase(self, phase: str, action: np.ndarray) -> np.ndarray:
        if phase != self.phase:
            self.phase, self.phase_steps = phase, 0
        return action
