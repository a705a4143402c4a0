"""A simulated user with privileged state, for reproducible experiments without a person.

It keeps a *shadow* scripted expert in step with the task (the expert's action at the current
state is what a competent operator would want; ``reference="teacher"`` makes it the task's
Markov teacher, which reads its phase off the state instead of its own history), compares the
robot's motion with it, and when a mistake persists it stops the robot after a human-like
reaction delay (the paper cites 1-2 s) with a correction for the state at the stop, long
(directional, in the robot's frame) or short (object-centric), drawn from many phrasings. It
can give vague or wrong corrections at set rates, as real users do, and can intervene: ``intervener="expert"``
lets the reference drive for a while (a perfect operator), ``"keyboard"`` drives the way a person
at olaf's keyboard teleoperation does (:class:`KeyboardOperator`: keys, not continuous actions,
held for a key press, chosen from what the person saw a reaction time ago, sometimes wrong).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from olaf.envs import make_expert
from olaf.envs.base import TaskEnv
from olaf.envs.expert import ScriptedExpert
from olaf.envs.geometry import yaw_of
from olaf.errors import ConfigError
from olaf.users import phrases
from olaf.users.base import FEEDBACK_KINDS, Correction, User
from olaf.users.human import TELEOP_SPEED

DWELL_PHASES = ("close", "release", "lift")
HOVER_PHASES = ("approach",)
TRANSLATION_AXES = ("x", "y", "z")
REFERENCES = ("plan", "teacher", "auto")
INTERVENERS = ("expert", "keyboard")


@dataclass
class SimulatedUserConfig:
    feedback: str = "long"
    # whose action is the reference: "plan" (the task's scripted state machine kept in step with
    # the robot), "teacher" (its Markov teacher: the same waypoints chosen from the state alone)
    # or "auto" (the teacher where the task has a checked one, else the plan)
    reference: str = "plan"
    delay_steps: tuple[int, int] = (20, 40)  # 1-2 s at 20 Hz
    vague_rate: float = 0.0
    wrong_rate: float = 0.0
    intervene: bool = False
    intervention_steps: tuple[int, int] = (30, 60)
    # who drives when the user takes over: "expert" (the reference's own action, a perfect
    # operator) or "keyboard" (a person at olaf's keyboard teleoperation, KeyboardOperator)
    intervener: str = "expert"
    key_lag_steps: int = 5  # 0.25 s at 20 Hz: a person's visuomotor reaction when steering
    key_hold_steps: int = 6  # 0.3 s: one key press drives this long (olaf.users.keyboard.HOLD_SECONDS)
    key_error_rate: float = 0.05  # a key decision goes the opposite way (the robot's left is the person's right)
    # detection thresholds (steps a symptom must persist)
    wrong_direction_steps: int = 10
    away_margin: float = 0.025  # metres the robot must recede from the expert's target
    stall_steps: int = 25
    gripper_steps: int = 4
    yaw_steps: int = 12

    def __post_init__(self) -> None:
        if self.feedback not in FEEDBACK_KINDS:
            raise ConfigError(f"feedback must be one of {FEEDBACK_KINDS}, got {self.feedback!r}")
        if self.reference not in REFERENCES:
            raise ConfigError(f"reference must be one of {REFERENCES}, got {self.reference!r}")
        if self.intervener not in INTERVENERS:
            raise ConfigError(f"intervener must be one of {INTERVENERS}, got {self.intervener!r}")
        for name in ("key_lag_steps", "key_hold_steps"):
            least = 1 if name == "key_hold_steps" else 0
            if getattr(self, name) < least:
                raise ConfigError(f"{name} must be >= {least}, got {getattr(self, name)}")
        for name in ("delay_steps", "intervention_steps"):
            low, high = getattr(self, name)
            if not 0 <= low <= high:
                raise ConfigError(f"{name} must be (low, high) with 0 <= low <= high, got {(low, high)}")
        for name in ("vague_rate", "wrong_rate", "key_error_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"{name} must be in [0, 1], got {getattr(self, name)}")


def reference_for(env: TaskEnv, reference: str) -> str:
    """The reference a task gets: ``auto`` is the Markov teacher where the task has one that passed
    its soundness check (``olaf.envs.CHECKED_TEACHERS``), the plan expert elsewhere."""
    from olaf.envs import CHECKED_TEACHERS

    if reference == "auto":
        return "teacher" if env.name in CHECKED_TEACHERS else "plan"
    return reference


def dominant_motion(reference: np.ndarray) -> tuple[str, int]:
    """The robot-frame axis and sign the reference action moves along most."""
    i = int(np.argmax(np.abs(reference[:3])))
    return TRANSLATION_AXES[i], 1 if reference[i] >= 0 else -1


class MistakeDetector:
    """Compares the robot's recent progress and gripper use with the shadow expert's."""

    def __init__(self, config: SimulatedUserConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        window = self.config.wrong_direction_steps + 1
        self.positions: deque[np.ndarray] = deque(maxlen=window)
        self.distances: deque[float] = deque(maxlen=window)
        self.phase = ""
        self.yaws: deque[float] = deque(maxlen=6)
        self.was_holding = 0
        self.counts = {name: 0 for name in ("stall", "close", "open", "yaw")}

    def _count(self, name: str, condition: bool) -> int:
        self.counts[name] = self.counts[name] + 1 if condition else 0
        return self.counts[name]

    def _track_goal(self, phase: str, target: np.ndarray | None, eef: np.ndarray) -> None:
        """Distances to the shadow expert's current target, restarted when its phase changes."""
        if target is None:
            return
        if self.phase != phase:
            self.phase = phase
            self.positions.clear()
            self.distances.clear()
        self.positions.append(eef)
        # Approaching means getting over the object: coming down early is not moving away.
        axes = slice(0, 2) if phase in HOVER_PHASES else slice(0, 3)
        self.distances.append(float(np.linalg.norm((eef - target)[axes])))

    def update(self, env: TaskEnv, action: np.ndarray, reference: np.ndarray, holding: bool,
               releasing: bool, phase: str, target: np.ndarray | None) -> str | None:
        cfg = self.config
        eef = env.eef_pos
        self._track_goal(phase, target, eef)
        self.yaws.append(yaw_of(env.eef_mat))
        dropped = self.was_holding >= 5 and not holding and not releasing
        self.was_holding = self.was_holding + 1 if holding else 0
        if dropped:
            return "dropped_object"
        wanted = reference[:3]
        wants_motion = float(np.linalg.norm(wanted)) > 0.25
        if len(self.distances) == self.distances.maxlen:
            receding = self.distances[-1] - self.distances[0]
            commanded = float(action[:3] @ wanted) / (
                float(np.linalg.norm(action[:3]) * np.linalg.norm(wanted)) + 1e-9)
            # Moving away from where the expert is heading (by away_margin over the window), while
            # also asking to: the arm's motion lags its commands, so motion alone misjudges turns.
            at_object = not holding and float(np.linalg.norm(env.grasp_pos - eef)) < 0.025
            settling = phase in DWELL_PHASES or at_object  # grasping or letting go takes its time
            if (wants_motion and not settling and receding > cfg.away_margin and self.distances[-1] > 0.03
                    and commanded < 0.3):
                drift = np.abs(self.positions[-1] - self.positions[0])
                self.distances.clear()
                return "lateral_drift" if int(np.argmax(drift)) == 1 else "moving_away"
        speed = (float(np.linalg.norm(self.positions[-1] - self.positions[-2]))
                 if len(self.positions) >= 2 else 1.0)
        if self._count("stall", wants_motion and speed < 0.0008) >= cfg.stall_steps:
            return "stalling"
        robot_closes, reference_opens = action[6] > 0, reference[6] < 0
        far = float(np.linalg.norm(env.grasp_pos - eef)) > 0.03
        if self._count("close", robot_closes and reference_opens and far and not holding) >= cfg.gripper_steps:
            return "early_close"
        if self._count("open", holding and not robot_closes and not reference_opens) >= cfg.gripper_steps:
            return "opened_while_carrying"
        # Misaligned where it matters: the expert has (nearly) arrived and only needs to turn.
        turn = math.remainder(self.yaws[-1] - self.yaws[0], 2 * math.pi)
        only_turn = abs(reference[5]) > 0.3 and float(np.linalg.norm(wanted)) < 0.35
        turning_right_way = turn * reference[5] > 0 and abs(turn) > 0.01
        asks_right_way = action[5] * reference[5] > 0 and abs(action[5]) > 0.1
        if self._count("yaw", only_turn and not (turning_right_way or asks_right_way)) >= cfg.yaw_steps:
            return "yaw_misalignment"
        return None


class KeyboardOperator:
    """A person driving with olaf's keyboard teleoperation (``olaf.users.human.TELEOP_KEYS``).

    Every ``key_hold_steps`` the person chooses keys from the reference action they saw
    ``key_lag_steps`` ago: the key of the reference's largest translation, a second one where
    another axis needs at least half as much, a turn key where the yaw asks for more than a key's
    worth of a translation's share; each key drives its axis at ``TELEOP_SPEED``, nothing in
    between. With ``key_error_rate`` a decision presses the opposite of its main key. The
    gripper follows the reference it saw, so it too closes or opens a reaction time late."""

    def __init__(self, config: SimulatedUserConfig, rng: np.random.Generator) -> None:
        self.config, self.rng = config, rng
        self.seen: deque[np.ndarray] = deque(maxlen=config.key_lag_steps + 1)
        self.keys: list[tuple[int, float]] = []
        self.gripper = -1.0
        self.steps = 0

    def choose(self, reference: np.ndarray) -> None:
        xyz = np.abs(reference[:3])
        order = [int(i) for i in np.argsort(-xyz, kind="stable") if xyz[i] > 1e-3]
        keys = [(i, TELEOP_SPEED * math.copysign(1.0, reference[i])) for i in order[:2]
                if i == order[0] or xyz[i] >= 0.5 * xyz[order[0]]]
        if abs(reference[5]) >= 0.5 * max(float(xyz.max()), 1e-3) and abs(reference[5]) > 0.05:
            keys.append((5, TELEOP_SPEED * math.copysign(1.0, reference[5])))
        if keys and self.rng.random() < self.config.key_error_rate:
            axis, value = keys[0]
            keys[0] = (axis, -value)
        self.keys = keys
        self.gripper = 1.0 if reference[6] > 0 else -1.0

    def act(self, reference: np.ndarray) -> np.ndarray:
        self.seen.append(np.asarray(reference, dtype=np.float64))
        if self.steps % self.config.key_hold_steps == 0:
            self.choose(self.seen[0])  # what the person saw a reaction time ago
        self.steps += 1
        action = np.zeros(len(reference))
        for axis, value in self.keys:
            action[axis] = value
        action[6] = self.gripper
        return action


class SimulatedUser(User):
    name = "simulated"

    def __init__(self, config: SimulatedUserConfig | None = None, seed: int = 0) -> None:
        self.config = config or SimulatedUserConfig()
        self.rng = np.random.default_rng(seed)
        self.detector = MistakeDetector(self.config)
        self.shadow: ScriptedExpert | None = None
        self._env_id: int | None = None

    def reset(self, env: TaskEnv, seed: int) -> None:
        self.rng = np.random.default_rng(seed + 7_919)
        if self._env_id != id(env):
            self.shadow = make_expert(env, reference=reference_for(env, self.config.reference))
            self._env_id = id(env)
        self.shadow.reset(seed)
        self.detector.reset()
        self.pending: tuple[int, str] | None = None  # (stop step, mistake)
        self.onset = -1
        self.intervention_left = 0
        self.operator: KeyboardOperator | None = None

    def reference(self, env: TaskEnv) -> np.ndarray:
        """The shadow expert's action at the current state."""
        self.shadow.sync()
        return self.shadow.act()

    def observe(self, env: TaskEnv, action: np.ndarray) -> Correction | None:
        reference = self.reference(env)
        holding = bool(env.holding())
        releasing = self.shadow.phase in ("release", "retreat", "rise", "reach_lid", "push_lid")
        mistake = self.detector.update(env, action, reference, holding, releasing, self.shadow.phase,
                                       self.shadow.target)
        if self.pending is None and mistake is not None:
            low, high = self.config.delay_steps
            self.onset = env.t
            self.pending = (env.t + int(self.rng.integers(low, high + 1)), mistake)
        if self.pending is not None and env.t >= self.pending[0]:
            mistake = self.pending[1]
            self.pending = None
            self.detector.reset()
            if mistake == "early_close" and holding:
                return None  # it closed early but caught the object anyway: nothing to correct
            return self.correct(env, mistake, reference, self.onset)
        return None

    # ----- what to say -----
    def wording_stage(self, env: TaskEnv) -> str:
        """The stage whose goal the reference action is pursuing (the shadow expert may be
        re-approaching while the task's stage still says grasp, say): its words fit the motion."""
        phase = self.shadow.phase
        entries = [stage for stage, phases in self.shadow.phases_by_stage.items() if phases[0] == phase]
        return entries[0] if entries else env.stage()

    def correct(self, env: TaskEnv, mistake: str, reference: np.ndarray, onset: int) -> Correction:
        """The correction for ``mistake`` at the current state, with the intent behind it."""
        stage = self.wording_stage(env)
        obj, purpose = env.stage_goals[stage]
        intent = self.intent(env, mistake, reference, obj, stage)
        kind = self.config.feedback
        if kind == "none":
            return Correction("", kind, mistake, intent, onset)
        motion = intent["motion"]
        wrong = self.rng.random() < self.config.wrong_rate
        if motion is not None and wrong:
            motion = {"axis": motion["axis"], "sign": -motion["sign"]}
        fields = {"obj": obj, "purpose": purpose, "item": env.object_noun,
                  "dir": phrases.DIRECTIONS.get((motion["axis"], motion["sign"]), "") if motion else "",
                  "rot": phrases.ROTATIONS[motion["sign"]] if motion else ""}
        family = phrases.FAMILY[mistake]
        if family == "motion" and motion and motion["axis"] == "yaw":
            family = "rotation"
        if self.rng.random() < self.config.vague_rate:
            text, intent["vague"] = str(self.rng.choice(phrases.VAGUE)), True
        else:
            book = phrases.LONG if kind == "long" else phrases.SHORT
            text = str(self.rng.choice(book[family])).format(**fields)
            intent["wrong"] = bool(wrong and motion is not None)
        return Correction(text[0].upper() + text[1:], kind, mistake, intent, onset)

    def intent(self, env: TaskEnv, mistake: str, reference: np.ndarray, obj: str, stage: str) -> dict:
        """What the user means, from privileged state: the gripper command and the one motion
        (axis and sign in the robot's frame) that best fixes the mistake now."""
        gripper = None
        if mistake in ("early_close", "dropped_object"):
            gripper = "open"
        elif mistake == "opened_while_carrying":
            gripper = "close"
        if mistake == "yaw_misalignment":
            motion = {"axis": "yaw", "sign": 1 if reference[5] >= 0 else -1}
        elif float(np.linalg.norm(reference[:3])) < 0.05 and mistake == "opened_while_carrying":
            motion = None
        else:
            lateral = reference.copy()
            if self.shadow.phase in HOVER_PHASES and float(np.linalg.norm(reference[:2])) > 0.2:
                lateral[2] = 0.0  # over the object first: say which way, not "up"
            axis, sign = dominant_motion(lateral)
            motion = {"axis": axis, "sign": sign}
        return {"mistake": mistake, "stage": stage, "target": obj, "gripper": gripper, "motion": motion}

    # ----- intervention -----
    def wants_to_intervene(self) -> bool:
        if not self.config.intervene:
            return False
        low, high = self.config.intervention_steps
        self.intervention_left = int(self.rng.integers(low, high + 1))
        self.operator = KeyboardOperator(self.config, self.rng) if self.config.intervener == "keyboard" else None
        return True

    def intervene(self, env: TaskEnv) -> np.ndarray | None:
        if self.intervention_left <= 0:
            self.detector.reset()
            return None
        self.intervention_left -= 1
        reference = self.reference(env)
        return reference if self.operator is None else self.operator.act(reference)
