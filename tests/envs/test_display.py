"""The people's view: rendered apart from the policy's observations, which it must not change."""

from __future__ import annotations

import io
import time

import numpy as np

from olaf.envs import make_env
from olaf.envs.display import Display, project


def test_projection_of_a_camera_looking_down_its_minus_z() -> None:
    eye = np.eye(3)
    assert project(np.array([0.0, 0.0, -1.0]), np.zeros(3), eye, 90.0, 480) == (240.0, 240.0)
    right, up = project(np.array([0.5, 0.25, -1.0]), np.zeros(3), eye, 90.0, 480)
    assert right > 240 and up < 240  # +x is right in the image, +y is up (rows grow downward)
    assert project(np.array([0.0, 0.0, 1.0]), np.zeros(3), eye, 90.0, 480) is None  # behind the camera


def test_display_leaves_the_policy_images_alone() -> None:
    from PIL import Image

    with_view, without = make_env("can", cameras=True), make_env("can", cameras=True)
    display = Display(with_view, size=160)
    try:
        action = np.zeros(7)
        action[1] = 0.5
        for env in (with_view, without):
            env.reset(seed=3)
        display.submit(with_view)
        for _ in range(4):
            for env in (with_view, without):
                env.step(action)
            display.submit(with_view)
        for key in ("agentview_image", "robot0_eye_in_hand_image"):
            assert np.array_equal(with_view.obs[key], without.obs[key])
        deadline = time.time() + 30
        while not display.frame_id and time.time() < deadline:
            time.sleep(0.05)
        frame, _ = display.jpeg()
        assert Image.open(io.BytesIO(frame)).size == (320, 160) and not display.error
    finally:
        display.close()
        with_view.close()
        without.close()
