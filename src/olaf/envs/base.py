"""The task interface every olaf stage talks to, on top of a robosuite environment.

A ``TaskEnv`` owns one robosuite env and adds what OLAF needs beyond it: seeded resets with all
randomness from one generator, a fixed observation layout (robomimic's low-dim keys plus optional
84x84 cameras), privileged task state for experts and simulated users, named task stages, the
task's text for the LLM, and the textualized state for the relabel prompt.
"""

from __future__ import annotations

import json
import math
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

import numpy as np

from olaf.config import strict_from_dict
from olaf.data.schema import ACTION_DIM
from olaf.envs import geometry
from olaf.envs.robosuite_import import basic_panda_controller, robosuite
from olaf.errors import ConfigError, OlafError

LOW_DIM_KEYS = ("robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "object")
CAMERAS = ("agentview", "robot0_eye_in_hand")
IMAGE_KEYS = tuple(f"{camera}_image" for camera in CAMERAS)


@dataclass
class EnvConfig:
    """How to build a task environment; saved with datasets so a run can be rebuilt."""

    task: str
    horizon: int | None = None
    cameras: bool = False
    image_size: int = 84
    control_freq: int = 20
    fast: bool = True  # step through olaf.envs.fast (the same numbers as robosuite's env.step, faster)
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.horizon is not None and self.horizon < 1:
            raise ConfigError(f"horizon must be >= 1, got {self.horizon}")
        if not 16 <= self.image_size <= 512:
            raise ConfigError(f"image_size must be in [16, 512], got {self.image_size}")
        if self.control_freq < 1:
            raise ConfigError(f"control_freq must be >= 1, got {self.control_freq}")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EnvConfig:
        return strict_from_dict(cls, data)


@dataclass(frozen=True)
class PretrainDefaults:
    """How a task's pretrained policy is made: demo count and quality, policy and schedule.

    Chosen (benchmarks/pretrain/calibrate.py) so that the policy succeeds 30-75% of the time and fails in
    ways a person would correct; ``failures`` says what those failures look like.
    """

    demos: int = 20
    noise: float = 0.3
    jitter: float = 0.01
    policy: str = "mlp-gmm"
    preset: str = "cpu"
    epochs: int = 20
    steps_per_epoch: int = 200
    failures: str = ""


@dataclass
class StepResult:
    obs: dict[str, np.ndarray]
    reward: float
    done: bool
    success: bool
    stage: str


def cm(values: np.ndarray) -> list[int]:
    """Positions in metres as whole centimetres (Python ints: no int8 wrap-around)."""
    return [int(round(float(v) * 100.0)) for v in values]


def deg(values: np.ndarray) -> list[int]:
    """Angles in radians as whole degrees in [-180, 180)."""
    return [int(round(math.degrees(geometry.wrap_angle(float(v))))) for v in values]


class TaskEnv(ABC):
    """Base class of every task. Subclasses fill in the class attributes and the task hooks."""

    name: ClassVar[str]
    robosuite_env: ClassVar[str]
    default_horizon: ClassVar[int]
    stages: ClassVar[tuple[str, ...]]
    description: ClassVar[str]
    pretrain: ClassVar[PretrainDefaults] = PretrainDefaults()
    object_noun: ClassVar[str]
    # Other names a person may use for the objects in textual_state ("X Position" is called "x"):
    # the critic grounds "move closer to the bin" with them.
    landmark_aliases: ClassVar[dict[str, str]] = {}
    # stage -> (what the gripper should head for, the purpose in words), for corrections
    stage_goals: ClassVar[dict[str, tuple[str, str]]]
    # The gripper's opening in the state text (x1000) that reads as holding the task's object, open
    # interval: where its scripted demos grasp it (robosuite's finger-pad contact check), 1st to 99th
    # percentile widened by 3 on each side
    # (benchmarks/development/demo_speed.py --task on 20 demos, `olaf collect-demos --n 20 --seed 98000
    # --noise 0.2 --jitter 0.005`, 2026-12-22). The grounded rule's ``hold: task`` reads it; None: not measured.
    hold_opening: ClassVar[tuple[int, int] | None] = None

    def __init__(self, config: EnvConfig | None = None) -> None:
        self.config = config or EnvConfig(task=self.name)
        if self.config.task != self.name:
            raise OlafError(f"config is for task {self.config.task!r}, not {self.name!r}")
        self.horizon = self.config.horizon or self.default_horizon
        self._kwargs = self._robosuite_kwargs()
        self.env = self._build(self._kwargs)
        self._grasp_cache: dict[int, tuple] = {}  # object -> geom ids for is_grasping
        self._step = self.env.step
        if self.config.fast:
            from olaf.envs.fast import FastStepper

            self._step = FastStepper(self.env).step
        if self.config.cameras:
            self._configure_fast_rendering()
        self.t = 0
        self._rest_z = math.inf
        self._obs: dict[str, np.ndarray] = {}

    # ----- construction -----
    def _robosuite_kwargs(self) -> dict[str, Any]:
        size = self.config.image_size
        kwargs: dict[str, Any] = dict(
            robots="Panda",
            controller_configs=basic_panda_controller(),
            has_renderer=False,
            has_offscreen_renderer=self.config.cameras,
            use_camera_obs=self.config.cameras,
            use_object_obs=True,
            reward_shaping=False,
            control_freq=self.config.control_freq,
            horizon=self.horizon,
            ignore_done=True,
            hard_reset=False,
        )
        if self.config.cameras:
            kwargs.update(camera_names=list(CAMERAS), camera_heights=size, camera_widths=size)
        kwargs.update(self.task_kwargs())
        kwargs.update(self.config.extra)
        return kwargs

    def task_kwargs(self) -> dict[str, Any]:
        """Task-specific keyword arguments for the robosuite environment."""
        return {}

    def _build(self, kwargs: dict[str, Any]) -> Any:
        return robosuite.make(self.robosuite_env, **kwargs)

    def _configure_fast_rendering(self) -> None:
        """No multisampling, shadows or reflections, and an offscreen buffer the image's size.

        On a CPU renderer this cuts two 84x84 cameras from ~300 ms to ~40 ms per step.
        """
        import mujoco

        sim = self.env.sim
        model = sim.model._model
        model.vis.quality.offsamples = 0
        model.vis.global_.offwidth = self.config.image_size
        model.vis.global_.offheight = self.config.image_size
        context = sim._render_context_offscreen
        context.con.free()
        context._set_mujoco_context_and_buffers()
        context.scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        context.scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0

    # ----- episode -----
    def reset(self, seed: int | None = None) -> dict[str, np.ndarray]:
        """Start an episode; the same seed gives the same initial state and observations."""
        if seed is not None:
            # robosuite's samplers hold a reference to env.rng: reseed it in place.
            self.env.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
        self._activate_renderer()
        raw = self.env.reset()
        self.t = 0
        self._obs = self._convert_obs(raw)
        self._track_rest_height()
        return self._obs

    def step(self, action: np.ndarray) -> StepResult:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (ACTION_DIM,):
            raise ValueError(f"action must have shape ({ACTION_DIM},), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        self._activate_renderer()
        raw, reward, _, _ = self._step(np.clip(action, -1.0, 1.0))
        self.t += 1
        self._obs = self._convert_obs(raw)
        self._track_rest_height()
        success = self.is_success()
        return StepResult(
            obs=self._obs,
            reward=float(reward),
            done=success or self.t >= self.horizon,
            success=success,
            stage=self.stage(),
        )

    def _activate_renderer(self) -> None:
        """Make this env's GL context current: with several camera envs in one process, each
        would otherwise render into whichever context was made current last."""
        if self.config.cameras:
            self.env.sim._render_context_offscreen.gl_ctx.make_current()

    def _convert_obs(self, raw: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        obs = {
            "robot0_eef_pos": np.asarray(raw["robot0_eef_pos"], dtype=np.float64),
            "robot0_eef_quat": np.asarray(raw["robot0_eef_quat"], dtype=np.float64),
            "robot0_gripper_qpos": np.asarray(raw["robot0_gripper_qpos"], dtype=np.float64),
            "object": np.asarray(raw["object-state"], dtype=np.float64),
        }
        if self.config.cameras:
            for key in IMAGE_KEYS:
                # Offscreen renders come out bottom row first.
                obs[key] = np.ascontiguousarray(raw[key][::-1])
        return obs

    @property
    def obs(self) -> dict[str, np.ndarray]:
        return self._obs

    def get_state(self) -> np.ndarray:
        """Flattened simulator state (time, qpos, qvel), as robomimic stores in ``states``."""
        return np.asarray(self.env.sim.get_state().flatten(), dtype=np.float64)

    def set_state(self, state: np.ndarray) -> dict[str, np.ndarray]:
        """Restore a state from :meth:`get_state` and return the observation there."""
        state = np.asarray(state, dtype=np.float64)
        expected = self.get_state().shape
        if state.shape != expected:
            raise OlafError(f"state has shape {state.shape}, this task's states have shape {expected}")
        self.env.sim.set_state_from_flattened(state)
        self.env.sim.forward()
        self._activate_renderer()
        self._obs = self._convert_obs(self.env._get_observations(force_update=True))
        return self._obs

    def close(self) -> None:
        self.env.close()

    # ----- robot state -----
    def sim_body_pos(self, body: str) -> np.ndarray:
        return np.array(self.env.sim.data.body_xpos[self.env.sim.model.body_name2id(body)])

    def sim_body_mat(self, body: str) -> np.ndarray:
        return np.array(self.env.sim.data.body_xmat[self.env.sim.model.body_name2id(body)]).reshape(3, 3)

    def sim_site_pos(self, site: str) -> np.ndarray:
        return np.array(self.env.sim.data.site_xpos[self.env.sim.model.site_name2id(site)])

    @property
    def eef_pos(self) -> np.ndarray:
        return self._obs["robot0_eef_pos"].copy()

    @property
    def eef_mat(self) -> np.ndarray:
        return geometry.quat_to_mat(self._obs["robot0_eef_quat"])

    @property
    def gripper_opening(self) -> float:
        """Distance between the finger joints in metres (about 0.08 open, 0 closed)."""
        qpos = self._obs["robot0_gripper_qpos"]
        return float(qpos[0] - qpos[1])

    def is_grasping(self, object_geoms: Any) -> bool:
        """robosuite's ``_check_grasp`` for the robot's gripper (some geom of each finger pad touches a
        geom of the object), on contact geom ids with lookup tables instead of its per-contact loop
        over names; ``tests/envs/test_tasks.py`` checks it against robosuite's along episodes."""
        arms, objects = self._grasp_masks(object_geoms)
        data = self.env.sim.data._data
        if data.ncon == 0:
            return False
        geom1, geom2 = data.contact.geom1, data.contact.geom2
        obj1, obj2 = objects[geom1], objects[geom2]
        return any(all(((pad[geom1] & obj2) | (pad[geom2] & obj1)).any() for pad in pads) for pads in arms)

    def _grasp_masks(self, object_geoms: Any) -> tuple[list[list[np.ndarray]], np.ndarray]:
        """(per gripper, a geom-id mask of each finger pad; the object's geom-id mask), built once per
        object (the model outlives resets: hard_reset=False)."""
        import mujoco

        key = id(object_geoms)
        if key not in self._grasp_cache:
            model = self.env.sim.model._model

            def mask(names: Any) -> np.ndarray:
                out = np.zeros(model.ngeom, dtype=bool)
                for name in [names] if isinstance(names, str) else names:
                    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
                    if i >= 0:
                        out[i] = True
                return out

            names = getattr(object_geoms, "contact_geoms", object_geoms)
            grippers = self.env.robots[0].gripper
            grippers = grippers.values() if isinstance(grippers, dict) else [grippers]
            arms = [[mask(g.important_geoms[pad]) for pad in ("left_fingerpad", "right_fingerpad")] for g in grippers]
            self._grasp_cache[key] = (arms, mask(names), object_geoms)  # kept alive: its id stays its own
        arms, objects, _ = self._grasp_cache[key]
        return arms, objects

    @property
    @abstractmethod
    def grasp_object(self) -> Any:
        """The robosuite object the robot must pick up."""

    @property
    @abstractmethod
    def object_pos(self) -> np.ndarray:
        """Position of the object the robot must pick up."""

    @property
    def grasp_pos(self) -> np.ndarray:
        """Where on the object the gripper holds it."""
        return self.object_pos

    def holding(self) -> bool:
        """Grasped by robosuite's finger-pad contact check, or evidently carried: off its resting
        height, between the fingers and the gripper partly closed (the contact check misses
        grasps where one pad touches at an edge)."""
        if self.is_grasping(self.grasp_object):
            return True
        lifted = self.object_pos[2] > self._rest_z + 0.02
        between = np.linalg.norm(self.grasp_pos - self.eef_pos) < 0.03
        return bool(lifted and between and self.gripper_opening < 0.075)

    def replay_state(self, state: np.ndarray, t: int) -> dict[str, np.ndarray]:
        """Restore step ``t`` of a recorded episode, replayed in order from its first state (``t`` 0),
        so that what depends on the episode so far, the object's resting height that :meth:`holding`
        reads, is as it was when recorded; returns the observation there."""
        obs = self.set_state(state)
        self.t = t
        self._track_rest_height()
        return obs

    def _track_rest_height(self) -> None:
        z = float(self.object_pos[2])
        self._rest_z = min(self._rest_z, z) if self.t else z

    # ----- task hooks -----
    def is_success(self) -> bool:
        return bool(self.env._check_success())

    @abstractmethod
    def stage(self) -> str:
        """The current task stage (one of ``stages``) from privileged state."""

    def textual_state(self) -> dict[str, list[int]]:
        """Named integer vectors (cm, degrees) describing the scene, for the relabel prompt."""
        angles = geometry.eef_angles(self.eef_mat)
        return {"Robot Position": cm(self.eef_pos), "Robot Angles": deg(angles)}

    def state_text(self) -> str:
        """The textualized state as the paper prints it, one ``Name: [a b c]`` line per entry."""
        return "\n".join(f"{name}: [{' '.join(str(v) for v in values)}]" for name, values in
                         self.textual_state().items())

    def task_text(self) -> str:
        """The task paragraph of the LLM's context prompt: what the task is and its stages."""
        lines = [self.description, "", "The task has the following stages:", ""]
        lines += [f"{i}. {text}" for i, text in enumerate(self.stage_descriptions(), start=1)]
        return "\n".join(lines)

    def stage_descriptions(self) -> list[str]:
        return [stage.replace("_", " ").capitalize() for stage in self.stages]

    def env_args(self) -> dict[str, Any]:
        """robomimic's ``env_args`` (env_name, env_type=1 for robosuite, env_kwargs)."""
        return {
            "env_name": self.robosuite_env,
            "env_type": 1,
            "env_kwargs": json.loads(json.dumps(self._kwargs)),
            "olaf": {"task": self.name, "config": asdict(self.config)},
        }
