"""A robosuite task of our own: a table, one fixed fixture and one movable object, from MJCF.

robosuite ships neither Threading nor Coffee (they live only in NVIDIA's MimicGen source), so
they are authored here: the fixture and the object are MJCF files in ``assets/``, the object is
placed by robosuite's seeded sampler, and the success check is the olaf task's.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
from robosuite.models.arenas import TableArena
from robosuite.models.objects import MujocoXMLObject
from robosuite.models.tasks import ManipulationTask
from robosuite.utils.mjcf_utils import array_to_string
from robosuite.utils.observables import Observable, sensor
from robosuite.utils.placement_samplers import UniformRandomSampler
from robosuite.utils.transform_utils import convert_quat

ASSETS = Path(__file__).parent / "assets"


class XMLObject(MujocoXMLObject):
    """An MJCF object from our assets; ``free`` adds a free joint, else it is fixed in place."""

    def __init__(self, name: str, file: str, free: bool) -> None:
        joints = [dict(type="free", damping="0.0005")] if free else None
        super().__init__(str(ASSETS / file), name=name, joints=joints, obj_type="all",
                         duplicate_collision_geoms=True)


class TabletopTask(ManipulationEnv):
    """Fixture at a fixed table position, object sampled in a box with a yaw range."""

    fixture_file: str = ""
    object_file: str = ""
    fixture_pos: tuple[float, float] = (0.0, 0.0)
    object_x_range: tuple[float, float] = (0.0, 0.0)
    object_y_range: tuple[float, float] = (0.0, 0.0)
    object_yaw_range: tuple[float, float] | None = None
    object_z_offset: float = 0.01

    def __init__(self, robots: Any, success_fn: Callable[[], bool] | None = None,
                 table_full_size: tuple[float, float, float] = (0.8, 0.8, 0.05),
                 reset_hook: Callable[[], None] | None = None, use_object_obs: bool = True,
                 reward_shaping: bool = False, **kwargs: Any) -> None:
        self.table_full_size = table_full_size
        self.table_offset = np.array((0.0, 0.0, 0.8))
        self.use_object_obs = use_object_obs
        self.reward_shaping = reward_shaping
        self.success_fn = success_fn
        self.reset_hook = reset_hook
        self.placement_initializer = None
        super().__init__(robots=robots, **kwargs)

    def reward(self, action: Any = None) -> float:
        return 1.0 if self._check_success() else 0.0

    def _load_model(self) -> None:
        super()._load_model()
        xpos = self.robots[0].robot_model.base_xpos_offset["table"](self.table_full_size[0])
        self.robots[0].robot_model.set_base_xpos(xpos)
        arena = TableArena(table_full_size=self.table_full_size, table_offset=self.table_offset)
        arena.set_origin([0, 0, 0])
        self.fixture = XMLObject("fixture", self.fixture_file, free=False)
        fixture_pos = (self.fixture_pos[0], self.fixture_pos[1], self.table_offset[2])
        self.fixture.get_obj().set("pos", array_to_string(fixture_pos))
        self.movable = XMLObject("movable", self.object_file, free=True)
        self.placement_initializer = UniformRandomSampler(
            name="ObjectSampler",
            mujoco_objects=self.movable,
            x_range=list(self.object_x_range),
            y_range=list(self.object_y_range),
            rotation=self.object_yaw_range,
            rotation_axis="z",
            ensure_object_boundary_in_range=False,
            ensure_valid_placement=True,
            reference_pos=self.table_offset,
            z_offset=self.object_z_offset,
            rng=self.rng,
        )
        self.model = ManipulationTask(
            mujoco_arena=arena,
            mujoco_robots=[robot.robot_model for robot in self.robots],
            mujoco_objects=[self.fixture, self.movable],
        )

    def _setup_references(self) -> None:
        super()._setup_references()
        self.movable_body_id = self.sim.model.body_name2id(self.movable.root_body)
        self.fixture_body_id = self.sim.model.body_name2id(self.fixture.root_body)

    def _setup_observables(self) -> dict[str, Observable]:
        observables = super()._setup_observables()
        if not self.use_object_obs:
            return observables
        modality = "object"

        @sensor(modality=modality)
        def object_pos(obs_cache: dict) -> np.ndarray:
            return np.array(self.sim.data.body_xpos[self.movable_body_id])

        @sensor(modality=modality)
        def object_quat(obs_cache: dict) -> np.ndarray:
            return convert_quat(np.array(self.sim.data.body_xquat[self.movable_body_id]), to="xyzw")

        @sensor(modality=modality)
        def fixture_state(obs_cache: dict) -> np.ndarray:
            return self.fixture_features()

        prefix = self._get_arm_prefixes(self.robots[0])[0]
        sensors = [object_pos, object_quat,
                   self._get_obj_eef_sensor(prefix, "object_pos", "object_to_eef_pos", modality),
                   fixture_state]
        for s in sensors:
            observables[s.__name__] = Observable(name=s.__name__, sensor=s, sampling_rate=self.control_freq)
        return observables

    def fixture_features(self) -> np.ndarray:
        """Fixture state that the policy observes (positions, joint angles)."""
        return np.array(self.sim.data.body_xpos[self.fixture_body_id])

    def _reset_internal(self) -> None:
        super()._reset_internal()
        if not self.deterministic_reset:
            for pos, quat, obj in self.placement_initializer.sample().values():
                self.sim.data.set_joint_qpos(obj.joints[0], np.concatenate([np.array(pos), np.array(quat)]))
        if self.reset_hook is not None:
            self.reset_hook()

    def _check_success(self) -> bool:
        return bool(self.success_fn()) if self.success_fn is not None else False
