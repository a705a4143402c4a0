"""Camera frames as lerobot's MP4 files: AV1 (``libsvtav1``, yuv420p) written with PyAV, episodes
one after another in each file, and read back by timestamp as lerobot's decoders do."""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from olaf.data.lerobot.format import CHUNKS_SIZE, VIDEO_FILE_MB, VIDEO_PATH, av_module
from olaf.errors import DatasetError

VIDEO_CODEC, PIX_FMT, GOP, CRF = "libsvtav1", "yuv420p", 2, 30  # lerobot's encoder settings
TOLERANCE_S = 1e-4  # how far a frame's time may be from the one asked for (lerobot's tolerance_s)


@contextmanager
def scheduling_kept() -> Iterator[None]:
    """Give the calling thread back its scheduling policy after the AV1 encoder ran on it.

    SVT-AV1 (``libsvtav1``, lerobot's encoder) moves the thread that drives it to SCHED_FIFO
    priority 99 when it runs as root (measured with PyAV 15's SVT-AV1 4.3.0). Every thread and
    process started from that thread afterwards inherits it, and a busy one (a browser, a render
    thread) then starves the whole machine: a page test hung CI that way after an export.
    """
    if not hasattr(os, "sched_getscheduler"):  # not Linux
        yield
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        yield
    finally:
        if (os.sched_getscheduler(0), os.sched_getparam(0)) != (policy, param):
            os.sched_setscheduler(0, policy, param)



class VideoEncoder:
    """One camera's MP4 files: an open encoder that frames are appended to, episode after episode."""

    def __init__(self, root: Path, key: str, fps: int, shape: tuple[int, ...]) -> None:
        self.root, self.key, self.fps, self.shape = root, key, fps, shape
        self.chunk = self.file = 0
        self.container = None
        self.frames = 0  # in the current file

    def _open(self) -> None:
        av = av_module()
        path = self.root / VIDEO_PATH.format(video_key=self.key, chunk_index=self.chunk, file_index=self.file)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.container = av.open(str(path), "w")
        self.stream = self.container.add_stream(VIDEO_CODEC, rate=self.fps, options={"g": str(GOP), "crf": str(CRF)})
        self.stream.pix_fmt = PIX_FMT
        self.stream.height, self.stream.width = self.shape[0], self.shape[1]
        self.frames = self.bytes = 0

    def add_episode(self, frames: np.ndarray) -> dict[str, Any]:
        av = av_module()
        if self.container is not None and self.bytes / 2 ** 20 >= VIDEO_FILE_MB:
            self.close()
            self.chunk, self.file = (self.chunk + 1, 0) if self.file == CHUNKS_SIZE - 1 else (self.chunk, self.file + 1)
        if self.container is None:
            self._open()
        start = self.frames
        with scheduling_kept():
            for image in frames:
                frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
                frame.pts = self.frames
                for packet in self.stream.encode(frame):
                    self.bytes += packet.size
                    self.container.mux(packet)
                self.frames += 1
        prefix = f"videos/{self.key}"
        return {f"{prefix}/chunk_index": self.chunk, f"{prefix}/file_index": self.file,
                f"{prefix}/from_timestamp": start / self.fps, f"{prefix}/to_timestamp": self.frames / self.fps}

    def close(self) -> None:
        if self.container is not None:
            with scheduling_kept():
                for packet in self.stream.encode():
                    self.container.mux(packet)
                self.container.close()
            self.container = None

    def info(self) -> dict[str, Any]:
        av = av_module()
        with av.open(str(self.root / VIDEO_PATH.format(video_key=self.key, chunk_index=0, file_index=0))) as f:
            stream = f.streams.video[0]
            return {"video.height": stream.height, "video.width": stream.width,
                    "video.codec": stream.codec_context.codec.canonical_name, "video.pix_fmt": stream.pix_fmt,
                    "video.is_depth_map": False, "video.fps": int(stream.base_rate), "video.channels": 3,
                    "has_audio": False}



class VideoReader:
    """One camera's frames, episode after episode: a decoder kept open across the episodes of a
    file (they follow one another), reopened (with a seek) only when a file changes or time goes
    back. Each frame asked for is the decoded frame nearest its time, within ``TOLERANCE_S``."""

    def __init__(self, root: Path, key: str) -> None:
        self.root, self.key = root, key
        self.path: Path | None = None
        self.container = None
        self.decoded: Iterator[Any] = iter(())
        self.buffer: deque[tuple[float, np.ndarray]] = deque()

    def frames(self, chunk: int, file: int, times: np.ndarray) -> np.ndarray:
        """The frames at ``times`` (seconds from the file's start) as (T, H, W, 3) uint8."""
        path = self.root / VIDEO_PATH.format(video_key=self.key, chunk_index=chunk, file_index=file)
        if path != self.path or (self.buffer and times[0] < self.buffer[0][0] - TOLERANCE_S):
            self._open(path, float(times[0]))
        out = []
        with scheduling_kept():
            for t in times:
                while self.buffer and self.buffer[0][0] < t - TOLERANCE_S:
                    self.buffer.popleft()
                while not self.buffer:
                    frame = self._next(path)
                    if frame is None:
                        raise DatasetError(f"{path}: ends before the frame at {t:.4f} s")
                    if frame.time is not None and frame.time >= t - TOLERANCE_S:
                        self.buffer.append((float(frame.time), frame.to_ndarray(format="rgb24")))
                time, image = self.buffer[0]
                if abs(time - t) > TOLERANCE_S:
                    raise DatasetError(f"{path}: no frame at {t:.4f} s (the nearest is at {time:.4f} s)")
                out.append(image)
        return np.stack(out)

    def _next(self, path: Path) -> Any:
        try:
            return next(self.decoded, None)
        except av_module().error.FFmpegError as exc:
            raise DatasetError(f"{path}: cannot be decoded ({exc})") from None

    def _open(self, path: Path, start: float) -> None:
        av = av_module()
        self.close()
        if not path.exists():
            raise DatasetError(f"{path}: no such video file (the episodes table names it)")
        try:
            self.container = av.open(str(path))
            stream = self.container.streams.video[0]
            if start > 0 and stream.time_base is not None:
                self.container.seek(int(start / stream.time_base), stream=stream, backward=True)
        except (av.error.FFmpegError, IndexError) as exc:
            raise DatasetError(f"{path}: not a readable video ({exc})") from None
        self.path, self.decoded, self.buffer = path, self.container.decode(video=0), deque()

    def close(self) -> None:
        if self.container is not None:
            self.container.close()
            self.container = None
