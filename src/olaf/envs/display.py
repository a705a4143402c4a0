"""A view for people, separate from the policy's observations.

The policy sees its own 84x84 images; a person needs more to judge the gripper's height over the
table or when to stop. :class:`Display` renders the agentview and the wrist camera at ``size`` x
``size`` side by side, with the robot's frame drawn on the agentview at the gripper (arrows for
forward, left and up, as those words mean in a correction), in its own thread and GL context from
a copy of the simulator state: the control loop only copies the state vectors (microseconds) and is never
slowed by the renders (on this CPU's software renderer ~85 ms per 480x480 camera). Frames come out
as JPEG; :attr:`fps` is the rate reached.
"""

from __future__ import annotations

import io
import math
import threading
import time

import numpy as np

from olaf.envs.base import TaskEnv
from olaf.errors import OlafError

AXES = (("forward", (1.0, 0.0, 0.0), (230, 60, 60)), ("left", (0.0, 1.0, 0.0), (60, 200, 60)),
        ("up", (0.0, 0.0, 1.0), (70, 110, 255)))
ARROW_M = 0.08  # length of each drawn axis
CAMERAS = ("agentview", "robot0_eye_in_hand")
STATE_FIELDS = ("time", "qpos", "qvel", "act", "mocap_pos", "mocap_quat")  # what a render needs


def project(point: np.ndarray, cam_pos: np.ndarray, cam_mat: np.ndarray, fovy_deg: float,
            size: int) -> tuple[float, float] | None:
    """Pixel (column, row) of a world point in a MuJoCo camera (looking along its -z, y up), or None
    when the point is behind it."""
    local = cam_mat.T @ (np.asarray(point, dtype=np.float64) - cam_pos)
    if local[2] >= -1e-6:
        return None
    focal = 0.5 * size / math.tan(math.radians(fovy_deg) / 2)
    return size / 2 + focal * local[0] / -local[2], size / 2 - focal * local[1] / -local[2]


MIN_SIZE, MAX_SIZE = 64, 2048  # pixels a side: smaller shows nothing useful, larger exceeds GL buffers


class Display:
    """Renders people's views of ``env`` in a background thread; call :meth:`submit` after steps
    (from the thread that steps the env) and read :meth:`jpeg`."""

    def __init__(self, env: TaskEnv, size: int = 480, max_fps: float = 20.0, quality: int = 80) -> None:
        import mujoco

        if not MIN_SIZE <= size <= MAX_SIZE:
            raise OlafError(f"the display size must be {MIN_SIZE}-{MAX_SIZE} pixels, got {size}")
        if not max_fps > 0:
            raise OlafError(f"the display's frame rate must be > 0, got {max_fps}")
        self.mujoco = mujoco
        self.size, self.quality, self.period = size, quality, 1.0 / max_fps
        self.model = env.env.sim.model._model
        self.source = env.env.sim.data._data
        self.staging: dict[str, np.ndarray] = {}
        self.data = mujoco.MjData(self.model)
        self.cameras = [c for c in CAMERAS if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, c) >= 0]
        self.cam_ids = {c: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, c) for c in self.cameras}
        self.eef = np.zeros(3)
        self._eef_staged = np.zeros(3)
        self._lock = threading.Condition()
        self._new = False
        self._closed = False
        self._paused = False
        self.frame, self.frame_id, self.fps, self.error = b"", 0, 0.0, ""
        self._ready = threading.Event()
        vis = self.model.vis.global_
        saved = vis.offwidth, vis.offheight
        vis.offwidth, vis.offheight = max(vis.offwidth, size), max(vis.offheight, size)
        self.thread = threading.Thread(target=self._run, daemon=True, name="olaf-display")
        self.thread.start()
        self._ready.wait(30)  # the renderer's buffers are sized from the model at its creation...
        vis.offwidth, vis.offheight = saved  # ...then the policy's renderer keeps its own size

    def submit(self, env: TaskEnv) -> None:
        """Queue the env's current state for the next render (call after reset and steps)."""
        if getattr(env, "_obs", None) is None:
            return  # before the first reset there is nothing to show
        with self._lock:
            for field in STATE_FIELDS:
                self.staging[field] = np.array(getattr(self.source, field), copy=True)
            self._eef_staged = np.asarray(env.eef_pos, dtype=np.float64).copy()
            self._new = True
            self._lock.notify_all()

    def pause(self, paused: bool) -> None:
        """Stop (or resume) rendering; submitted states wait until resumed."""
        with self._lock:
            self._paused = paused
            self._lock.notify_all()

    def jpeg(self) -> tuple[bytes, int]:
        with self._lock:
            return self.frame, self.frame_id

    def wait_frame(self, after: int, timeout: float) -> tuple[bytes, int]:
        with self._lock:
            self._lock.wait_for(lambda: self.frame_id != after or self._closed, timeout)
            return self.frame, self.frame_id

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self._lock.notify_all()
        self.thread.join(timeout=5)

    def _renderer(self):
        """An offscreen MuJoCo renderer with its own GL context, on the backend robosuite uses
        (``MUJOCO_GL``, egl by default here): mujoco's ``Renderer`` would pick GLFW when mujoco was
        imported before that variable was set, and GLFW has no display to open on a server."""
        import os

        mujoco, size = self.mujoco, self.size
        backend = os.environ.get("MUJOCO_GL", "egl").lower()
        if backend == "osmesa":
            from mujoco.osmesa import GLContext
        elif backend == "egl":
            from mujoco.egl import GLContext
        else:
            raise RuntimeError(f"MUJOCO_GL={backend!r}: the display renders with egl or osmesa")
        context = GLContext(size, size)
        context.make_current()
        scene = mujoco.MjvScene(self.model, maxgeom=10000)
        option, perturb, camera = mujoco.MjvOption(), mujoco.MjvPerturb(), mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        con = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
        viewport = mujoco.MjrRect(0, 0, size, size)

        def render(cam_id: int) -> np.ndarray:
            camera.fixedcamid = cam_id
            mujoco.mjv_updateScene(self.model, self.data, option, perturb, camera, mujoco.mjtCatBit.mjCAT_ALL, scene)
            mujoco.mjr_render(viewport, scene, con)
            rgb = np.empty((size, size, 3), dtype=np.uint8)
            mujoco.mjr_readPixels(rgb, None, viewport, con)
            return rgb[::-1]  # OpenGL's rows come bottom first

        def close() -> None:
            con.free()
            context.free()

        return render, close

    def _run(self) -> None:
        try:
            render, close = self._renderer()
        except Exception as exc:  # no GL here: the page keeps the policy's own view
            self.error = f"no display render: {exc}"
            self._ready.set()
            return
        self._ready.set()
        times: list[float] = []
        try:
            while True:
                with self._lock:
                    self._lock.wait_for(lambda: (self._new and not self._paused) or self._closed)
                    if self._closed:
                        return
                    self.data.time = float(self.staging["time"])
                    for field in STATE_FIELDS[1:]:
                        getattr(self.data, field)[...] = self.staging[field]
                    self.eef = self._eef_staged.copy()
                    self._new = False
                self.mujoco.mj_forward(self.model, self.data)  # positions of everything, from the state
                start = time.perf_counter()
                images = [render(self.cam_ids[cam]) for cam in self.cameras]
                encoded = self._encode(images)
                with self._lock:
                    self.frame, self.frame_id = encoded, self.frame_id + 1
                    self._lock.notify_all()
                now = time.perf_counter()
                times = [t for t in times if now - t < 2.0] + [now]
                self.fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else 0.0
                spare = self.period - (now - start)
                if spare > 0:
                    time.sleep(spare)
        finally:
            close()

    def _encode(self, images: list[np.ndarray]) -> bytes:
        from PIL import Image, ImageDraw

        canvas = Image.new("RGB", (self.size * len(images), self.size))
        for i, image in enumerate(images):
            canvas.paste(Image.fromarray(image), (i * self.size, 0))
        if "agentview" in self.cam_ids:
            self._draw_frame(ImageDraw.Draw(canvas))
        buffer = io.BytesIO()
        canvas.save(buffer, format="JPEG", quality=self.quality)
        return buffer.getvalue()

    def _draw_frame(self, draw) -> None:
        cam = self.cam_ids["agentview"]
        pos, mat = self.data.cam_xpos[cam], self.data.cam_xmat[cam].reshape(3, 3)
        fovy = float(self.model.cam_fovy[cam])
        origin = project(self.eef, pos, mat, fovy, self.size)
        if origin is None:
            return
        for name, axis, color in AXES:
            tip = project(self.eef + ARROW_M * np.asarray(axis), pos, mat, fovy, self.size)
            if tip is None:
                continue
            draw.line([origin, tip], fill=color, width=3)
            dx, dy = tip[0] - origin[0], tip[1] - origin[1]
            length = math.hypot(dx, dy) or 1.0
            ux, uy = dx / length, dy / length
            for side in (1, -1):  # the arrow head
                draw.line([tip, (tip[0] - 10 * ux + 5 * side * uy, tip[1] - 10 * uy - 5 * side * ux)], fill=color,
                          width=3)
            draw.text((tip[0] + 4 * ux + 2, tip[1] + 4 * uy - 6), name, fill=color)
