"""Import robosuite quietly and build its 7-D BASIC (OSC_POSE, delta) controller config.

robosuite logs a dozen warnings at import (no private macro file, optional robot packages) and
for every controller part a Panda does not have. They are noise for our users, so we give
robosuite a private macro module that sets its console log level to ERROR before it loads.
"""

from __future__ import annotations

import os
import sys
import types
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")


def _install_quiet_macros() -> None:
    if "robosuite.macros_private" not in sys.modules:
        private = types.ModuleType("robosuite.macros_private")
        private.CONSOLE_LOGGING_LEVEL = "ERROR"
        private.FILE_LOGGING_LEVEL = None
        sys.modules["robosuite.macros_private"] = private


_install_quiet_macros()

import robosuite  # noqa: E402
from robosuite.controllers import load_composite_controller_config  # noqa: E402

ARM_PART = "right"


def basic_panda_controller() -> dict[str, Any]:
    """BASIC composite controller for a single Panda: OSC_POSE arm in delta mode plus gripper.

    Actions are ``[dx, dy, dz, droll, dpitch, dyaw, grip]`` in [-1, 1] in the robot base frame
    (the world frame for the Panda on a table); grip -1 opens, +1 closes.
    """
    config = load_composite_controller_config(controller="BASIC", robot="Panda")
    config["body_parts"] = {ARM_PART: config["body_parts"][ARM_PART]}
    arm = config["body_parts"][ARM_PART]
    if arm.get("type") != "OSC_POSE" or arm.get("input_type", "delta") != "delta":
        raise RuntimeError(f"robosuite's BASIC controller is not OSC_POSE delta: {arm}")
    return config


__all__ = ["robosuite", "basic_panda_controller"]
