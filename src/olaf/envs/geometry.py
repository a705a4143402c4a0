"""Small rotation helpers in numpy (quaternions are xyzw, as robosuite gives them)."""

from __future__ import annotations

import math

import numpy as np

# The Panda's end effector at rest points straight down: its x axis along world +x, its y axis
# (the finger axis) along world -y, its z axis along world -z.
TOP_DOWN = np.diag([1.0, -1.0, -1.0])


def quat_to_mat(quat_xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = (float(v) for v in quat_xyzw)
    n = x * x + y * y + z * z + w * w
    if n < 1e-12:
        return np.eye(3)
    s = 2.0 / n
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
        ]
    )


def rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def mat_to_axis_angle(mat: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, radians) of a rotation matrix."""
    cos = float(np.clip((np.trace(mat) - 1.0) / 2.0, -1.0, 1.0))
    angle = math.acos(cos)
    if angle < 1e-9:
        return np.zeros(3)
    if math.pi - angle < 1e-6:
        # Near 180 degrees: axis from the largest diagonal element.
        i = int(np.argmax(np.diag(mat)))
        axis = np.zeros(3)
        axis[i] = math.sqrt(max((mat[i, i] + 1.0) / 2.0, 0.0))
        for j in range(3):
            if j != i:
                axis[j] = mat[i, j] / (2.0 * axis[i])
        return axis / np.linalg.norm(axis) * angle
    axis = np.array([mat[2, 1] - mat[1, 2], mat[0, 2] - mat[2, 0], mat[1, 0] - mat[0, 1]])
    return axis / (2.0 * math.sin(angle)) * angle


def mat_to_euler_xyz(mat: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (radians) such that ``mat = Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    pitch = math.asin(float(np.clip(-mat[2, 0], -1.0, 1.0)))
    roll = math.atan2(mat[2, 1], mat[2, 2])
    yaw = math.atan2(mat[1, 0], mat[0, 0])
    return np.array([roll, pitch, yaw])


def yaw_of(mat: np.ndarray) -> float:
    """Heading (radians) of a frame's x axis projected on the world's horizontal plane."""
    return math.atan2(mat[1, 0], mat[0, 0])


def wrap_angle(angle: float, period: float = 2 * math.pi) -> float:
    """Wrap into [-period/2, period/2)."""
    return (angle + period / 2) % period - period / 2


def eef_angles(eef_mat: np.ndarray) -> np.ndarray:
    """End-effector roll/pitch/yaw (radians) relative to the top-down rest orientation."""
    return mat_to_euler_xyz(eef_mat @ TOP_DOWN.T)
