"""A person as the user: they watch, stop the robot, type what it should have done, and may take
over with the keyboard and hand control back.

:class:`Controls` is the thread-safe mailbox between a front end (the terminal, the browser) and
the interaction loop: the front end posts what the person does, :class:`HumanUser` (the
:class:`~olaf.users.base.User` the loop talks to) waits for it. The robot runs at the control
rate (20 Hz) so a person can follow it; while the person types, the robot holds still (the loop
does not step). Corrections are stored verbatim, limited in length.

Teleoperation is guarded twice: held keys are a dead-man's switch (not refreshed within
``KEY_TIMEOUT`` seconds, they count as released), and Stop halts the arm whoever drives it.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np

from olaf.data.interactions import check_correction, instruction_cues
from olaf.envs.base import TaskEnv
from olaf.errors import OlafError
from olaf.users.base import Correction, User

# Teleoperation keys -> (action index, sign). x forward, y the robot's left, z up, yaw.
TELEOP_KEYS = {
    "forward": (0, 1), "backward": (0, -1), "left": (1, 1), "right": (1, -1),
    "up": (2, 1), "down": (2, -1), "yaw_left": (5, 1), "yaw_right": (5, -1),
}
TELEOP_SPEED = 0.5  # fraction of the full action (0.5 = 2.5 cm per step at most)
# A dead-man's switch: held keys not refreshed within this many seconds count as released (the page
# re-sends the keys it holds several times a second; a page that goes silent stops the arm).
KEY_TIMEOUT = 0.4


@dataclass
class Controls:
    """What the person has asked for; every method is safe to call from any thread."""

    hz: float = 20.0
    key_timeout: float = KEY_TIMEOUT
    _lock: threading.Condition = field(default_factory=threading.Condition, repr=False)
    started: bool = False
    stop_requested: bool = False
    correction: str | None = None
    take_over: bool = False
    released: bool = False
    pressed: frozenset[str] = frozenset()
    pressed_at: float = 0.0  # when the front end last sent the keys it holds (time.monotonic)
    halted: bool = False  # a Stop while intervening: held keys move nothing until they are let go
    gripper_closed: bool = False
    quit: bool = False
    # idle, waiting, running, stopped, correcting, reading, confirm, confirmed, intervening, saving, saved
    status: str = "idle"
    confirmed: bool = False
    readback: dict | None = None  # what the critic made of the correction being confirmed

    def start(self) -> None:
        with self._lock:
            self.started = True
            self._lock.notify_all()

    def stop(self) -> bool:
        """Stop the arm, whoever drives it: the policy (the loop asks for a correction) or the
        person's keys (they stop counting until let go). False: nothing was moving."""
        with self._lock:
            stopped = False
            if self.status == "running":
                self.stop_requested = stopped = True
            elif self.status == "intervening":
                self.pressed, self.halted, stopped = frozenset(), True, True
            self._lock.notify_all()
            return stopped

    def correct(self, text: str, take_over: bool = False, confirm: bool = False) -> None:
        """Post a correction (again, to rephrase one being confirmed). With a read-back, the loop
        shows what the critic made of it and waits for :meth:`confirm`, unless ``confirm``."""
        text = check_correction(text)
        with self._lock:
            if self.status not in ("stopped", "confirm"):
                raise OlafError("the robot is not stopped: stop it before correcting it")
            self.correction, self.take_over, self.confirmed = text, bool(take_over), bool(confirm)
            self.status = "correcting"
            self._lock.notify_all()

    def confirm(self, take_over: bool | None = None) -> None:
        """Use the correction as read back (optionally changing whether to take over)."""
        with self._lock:
            if self.status != "confirm":
                raise OlafError("there is no read-back to confirm: send a correction first")
            self.confirmed = True
            if take_over is not None:
                self.take_over = bool(take_over)
            self._lock.notify_all()

    def keys(self, pressed: list[str], gripper_closed: bool | None = None) -> None:
        if not isinstance(pressed, list) or not all(isinstance(k, str) for k in pressed):
            raise OlafError("pressed must be a list of key names")
        if gripper_closed is not None and not isinstance(gripper_closed, bool):
            raise OlafError("gripper_closed must be true, false or absent")
        unknown = sorted(set(pressed) - set(TELEOP_KEYS))
        if unknown:
            raise OlafError(f"unknown teleoperation keys {unknown}; known: {', '.join(TELEOP_KEYS)}")
        with self._lock:
            if self.halted and pressed:
                return  # stopped: the keys held through the Stop must be let go first
            self.halted = False
            self.pressed, self.pressed_at = frozenset(pressed), time.monotonic()
            if gripper_closed is not None:
                self.gripper_closed = bool(gripper_closed)

    def _held(self) -> frozenset[str]:
        """The keys still held (the lock held): none once the front end has not refreshed them in time."""
        if self.pressed and time.monotonic() - self.pressed_at > self.key_timeout:
            self.pressed = frozenset()
        return self.pressed

    def release(self) -> None:
        with self._lock:
            self.released = True
            self._lock.notify_all()

    def set_status(self, status: str) -> None:
        with self._lock:
            self.status = status
            self._lock.notify_all()

    def close(self) -> None:
        with self._lock:
            self.quit = True
            self._lock.notify_all()

    def wait(self, predicate, timeout: float | None = None) -> bool:
        with self._lock:
            return self._lock.wait_for(lambda: predicate() or self.quit, timeout)

    def snapshot(self) -> dict:
        with self._lock:
            return {"status": self.status, "started": self.started, "pressed": sorted(self._held()),
                    "halted": self.halted, "gripper_closed": self.gripper_closed, "readback": self.readback}


class Quit(KeyboardInterrupt):
    """The person closed the session: the loop stops as on Ctrl-C, finished episodes are kept."""


class HumanUser(User):
    name = "human"

    def __init__(self, controls: Controls, kind: str = "person", on_step=None, reader=None) -> None:
        self.controls = controls
        self.kind = kind
        self.on_step = on_step  # called with the env after every step (the browser's camera view)
        self.reader = reader  # olaf.critic.readback.Reader: says back what the critic made of a correction
        self.readbacks: list[dict] = []  # this episode's, in order (the last one per stop was used)
        self.steps = 0
        self._last = 0.0

    def _pace(self, env: TaskEnv) -> None:
        self.steps = env.t
        if self.on_step is not None:
            self.on_step(env)
        period = 1.0 / self.controls.hz if self.controls.hz > 0 else 0.0
        delay = self._last + period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        self._last = time.monotonic()

    def reset(self, env: TaskEnv, seed: int) -> None:
        c = self.controls
        self.readbacks = []
        with c._lock:
            c.stop_requested, c.correction, c.take_over, c.released = False, None, False, False
            c.confirmed, c.readback = False, None
            c.status = "waiting"
        if self.on_step is not None:
            self.on_step(env)
        if not c.wait(lambda: c.started):
            raise Quit()
        with c._lock:
            c.started, c.status = False, "running"
            c.gripper_closed = False
        self._last = time.monotonic()

    def observe(self, env: TaskEnv, action: np.ndarray) -> Correction | None:
        c = self.controls
        self._pace(env)
        if c.quit:
            raise Quit()
        if not c.stop_requested:
            return None
        with c._lock:
            c.status, c.stop_requested = "stopped", False
        if not c.wait(lambda: c.correction is not None):
            raise Quit()
        while True:
            with c._lock:
                text, c.correction = c.correction, None
                confirmed = c.confirmed
            if self.reader is None:
                break
            with c._lock:
                c.status = "reading"
            readback = {"step": int(env.t), **self.reader.read(env, text, action).to_dict(), "used": False,
                        "flags": instruction_cues(text)}  # orders to the model, not about the robot: shown
            self.readbacks.append(readback)
            with c._lock:
                c.readback, c.status = readback, "confirm"
            if confirmed:
                break
            if not c.wait(lambda: c.confirmed or c.correction is not None):
                raise Quit()
            with c._lock:
                if c.correction is None:  # confirmed as read back
                    readback["used"] = True
                    break
        with c._lock:
            c.readback, c.confirmed = None, False
            if c.status == "confirm":
                c.status = "confirmed"
            c.gripper_closed = float(action[6]) > 0
            c._lock.notify_all()
        if self.readbacks and confirmed:
            self.readbacks[-1]["used"] = True
        return Correction(text=text, kind=self.kind, mistake="", intent={}, onset=-1)

    def wants_to_intervene(self) -> bool:
        c = self.controls
        with c._lock:
            wanted, c.take_over = c.take_over, False
            c.released, c.halted, c.pressed = False, False, frozenset()
            c.status = "intervening" if wanted else "saving"
        return wanted

    def intervene(self, env: TaskEnv) -> np.ndarray | None:
        c = self.controls
        self._pace(env)
        if c.quit:
            raise Quit()
        with c._lock:
            if c.released:
                c.released, c.status = False, "running"
                return None
            pressed, closed = c._held(), c.gripper_closed
        action = np.zeros(7)
        for key in pressed:
            index, sign = TELEOP_KEYS[key]
            action[index] += sign * TELEOP_SPEED
        action[6] = 1.0 if closed else -1.0
        return action
