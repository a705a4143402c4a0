"""``olaf interact --user keyboard``: teach the robot from a terminal.

Enter starts an episode; space stops the robot; then type the correction (Enter) and answer
whether to take over. The terminal then says what the critic made of the correction ("read as:
left, keep the gripper. relabel: +y (left) by 0.2 ...") and asks whether to use it; "n" lets the
person type it again. Taking over: w/s forward/backward, a/d left/right (the robot's), r/f up/down,
q/e turn left/right, g toggles the gripper, x (or Enter) hands the robot back. Ctrl-C or ``Q``
ends the session; finished episodes are kept.
"""

from __future__ import annotations

import os
import select
import sys
import termios
import threading
import time
import tty
from typing import TextIO

from olaf.errors import OlafError
from olaf.users.human import Controls, HumanUser

KEYMAP = {"w": "forward", "s": "backward", "a": "left", "d": "right", "r": "up", "f": "down",
          "q": "yaw_left", "e": "yaw_right"}
HOLD_SECONDS = 0.3  # a key press drives the robot this long (terminals do not report key release)
HELP = ("keys: Enter start | space stop | while driving: w/s a/d r/f q/e move, g gripper, x hand back | "
        "Q quit")


class KeyboardUser(HumanUser):
    name = "keyboard"

    def __init__(self, hz: float = 20.0, stdin: TextIO | None = None, stdout: TextIO | None = None,
                 reader=None) -> None:
        """``reader``: an :class:`olaf.critic.readback.Reader` that says back what the critic made of each
        correction (built by the caller, with the K the labels use), or None for no read-back."""
        if reader is not None:
            reader.warm()
        super().__init__(Controls(hz=hz), kind="person", reader=reader)
        self.stdin = stdin or sys.stdin
        self.stdout = stdout or sys.stdout
        if not self.stdin.isatty():
            raise OlafError("--user keyboard needs a terminal (stdin is not one)")
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def say(self, text: str) -> None:
        self.stdout.write(text.replace("\n", "\r\n") + "\r\n")
        self.stdout.flush()

    def _read_key(self, timeout: float) -> str | None:
        ready, _, _ = select.select([self.stdin], [], [], timeout)
        return os.read(self.stdin.fileno(), 1).decode(errors="replace") if ready else None

    def _line(self, prompt: str, attrs) -> str:
        termios.tcsetattr(self.stdin.fileno(), termios.TCSADRAIN, attrs)
        try:
            self.stdout.write(prompt)
            self.stdout.flush()
            return self.stdin.readline().rstrip("\n")
        finally:
            tty.setcbreak(self.stdin.fileno())

    def _run(self) -> None:
        fd = self.stdin.fileno()
        attrs = termios.tcgetattr(fd)
        tty.setcbreak(fd)
        c, held_until, shown = self.controls, 0.0, ""
        try:
            self.say(HELP)
            while not c.quit:
                status = c.snapshot()["status"]
                if status != shown and status not in ("idle", "correcting", "confirm", "confirmed"):
                    shown = status
                    self.say({"waiting": "ready: press Enter to start the episode",
                              "running": "robot running: press space to stop it",
                              "intervening": "you drive: w/s a/d r/f q/e, g gripper, x to hand back",
                              "stopped": "stopped",
                              "reading": "reading your correction...",
                              "saving": "episode done"}.get(status, status))
                readback = c.snapshot()["readback"]
                if status == "confirm" and readback is not None:
                    shown = status
                    if readback.get("ok"):
                        self.say(f"read as: {readback['intent']}. relabel: {readback['move']}")
                    else:
                        self.say(f"read as: {readback.get('intent') or '?'}; no relabel ({readback.get('error')})")
                    answer = self._line("use it? [Y/n] (n: type it again) ", attrs)
                    try:
                        if answer.strip().lower().startswith("n"):
                            text = self._line("correction> ", attrs)
                            c.correct(text, take_over=c.take_over)
                        else:
                            c.confirm()
                            c.wait(lambda: c.status != "confirm", timeout=5.0)  # the loop has taken it
                    except OlafError as exc:
                        self.say(f"not taken: {exc}")
                    continue
                if status == "stopped":
                    text = self._line(f"stopped at step {self.steps}. correction> ", attrs)
                    answer = self._line("take over with the keyboard? [y/N] ", attrs)
                    try:
                        c.correct(text, take_over=answer.strip().lower().startswith("y"))
                    except OlafError as exc:
                        self.say(f"not taken: {exc}")
                    continue
                key = self._read_key(0.05)
                if key is None:
                    if status == "intervening" and held_until and time.monotonic() > held_until:
                        c.keys([])
                        held_until = 0.0
                    continue
                if key == "Q" or key == "\x03":
                    c.close()
                elif status == "waiting" and key in "\r\n":
                    c.start()
                elif status == "running" and key == " ":
                    c.stop()
                elif status == "intervening":
                    if key in KEYMAP:
                        c.keys([KEYMAP[key]])
                        held_until = time.monotonic() + HOLD_SECONDS
                    elif key == "g":
                        c.keys([], gripper_closed=not c.snapshot()["gripper_closed"])
                    elif key in "x\r\n":
                        c.keys([])
                        c.release()
        finally:
            termios.tcsetattr(fd, termios.TCSADRAIN, attrs)
