"""``olaf serve``: teach the robot from a web page.

The page shows the live camera view of the rollout and has Start / Stop (button and space bar),
a box for the correction, keyboard teleoperation to intervene (WASD / arrows, R/F, Q/E, G) and
Release. Every episode goes into the interaction dataset exactly as the simulated user's do
(same labels, same K, written episode by episode). From the page the person can then relabel
(the grounded rule chosen on development seeds, read by the read-back's critic), retrain on demos +
relabeled data, and evaluate: success before and after.

Safety: binds 127.0.0.1 by default; on any other address a token is required (``--token`` or
``OLAF_SERVE_TOKEN``) on every request. One connection drives the robot at a time: the first to
press Start holds it (until it stays silent for ``DRIVER_TIMEOUT`` seconds); another gets 409,
but any page's Stop halts the arm, the policy's or the person's keys (which also expire unless the
page re-sends them: :data:`olaf.users.human.KEY_TIMEOUT`). A connection that goes silent for
``CONNECTION_TIMEOUT`` seconds is closed; SIGTERM ends the session as Ctrl-C does.
"""

from __future__ import annotations

import contextlib
import hmac
import ipaddress
import json
import os
import secrets
import struct
import threading
import time
import zlib
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlparse

import numpy as np

from olaf.critic import DEFAULT_CRITIC, critic_traits
from olaf.data.hdf5 import check_output_path
from olaf.data.interactions import DEFAULT_K, INTERACT_ATTR
from olaf.data.recording import recording
from olaf.envs import make_env
from olaf.envs.base import EnvConfig
from olaf.errors import OlafError
from olaf.evaluate import check_task
from olaf.interact import make_reader, run_interaction_episode
from olaf.policies.checkpoint import load_policy
from olaf.policies.runner import PolicyRunner
from olaf.relabel import CHOSEN_GROUNDED, RelabelConfig
from olaf.seeds import interaction_seed
from olaf.signals import Terminated, stop_on_sigterm
from olaf.users.human import Controls, HumanUser, Quit

PAGE = Path(__file__).with_name("web") / "index.html"
DRIVER_TIMEOUT = 60.0
CONNECTION_TIMEOUT = 20.0  # seconds a connection may wait on its client between reads or writes
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")
MAX_BODY = 4096


def png(image: np.ndarray, scale: int = 1) -> bytes:
    """An RGB uint8 image as PNG bytes (zlib only)."""
    if scale > 1:
        image = image.repeat(scale, axis=0).repeat(scale, axis=1)
    h, w, _ = image.shape
    raw = b"".join(b"\x00" + image[y].tobytes() for y in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


MJPEG_BOUNDARY = "olafframe"


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


@dataclass
class ServeConfig:
    task: str
    policy: str
    out: str
    demos: str | None = None
    host: str = "127.0.0.1"
    port: int = 8000
    token: str | None = None
    k: int = DEFAULT_K
    max_stops: int = 3
    hz: float = 20.0
    seed: int = 0
    overwrite: bool = False
    # retraining from the page; None: the task's schedule as the retrained policy's recipe gives it
    # (olaf.retrain.retrain_config: the transformer's twice the task's epochs)
    epochs: int | None = None
    eval_n: int = 10
    device: str = "auto"  # where the page's retraining runs
    readback: str = DEFAULT_CRITIC  # the critic that says back what it made of each correction ("none": off)
    display: int = 480  # size of the people's view (agentview + wrist, drawn apart from the policy's); 0: off
    speech_prompt: bool = True  # give the transcriber the task's object words (benchmarks/reader/speech_wer.py)

    def __post_init__(self) -> None:
        from olaf.envs import TASKS
        from olaf.envs.display import MAX_SIZE, MIN_SIZE

        TASKS.check(self.task)
        if not 0 <= self.port <= 65535:
            raise OlafError(f"port must be 0-65535, got {self.port}")
        if not 0 <= self.hz < float("inf"):
            raise OlafError(f"hz must be >= 0 (0: as fast as it steps), got {self.hz}")
        if self.display and not MIN_SIZE <= self.display <= MAX_SIZE:
            raise OlafError(f"display must be 0 (off) or {MIN_SIZE}-{MAX_SIZE}, got {self.display}")
        for name in ("k", "max_stops", "eval_n"):
            if getattr(self, name) < 1:
                raise OlafError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.epochs is not None and self.epochs < 1:
            raise OlafError(f"epochs must be >= 1 (or left out: the task's schedule), got {self.epochs}")


def page_relabel_critic(readback: str) -> str | None:
    """The critic whose reading the page's pipeline grounds: the read-back's, so the move said back
    is the one applied; None (the default, the embedded critic) where the read-back is off or its
    critic writes actions, which the grounded rule does not ground (its read-back then says so)."""
    if readback == "none" or critic_traits(readback).writes_actions:
        return None
    return readback


class Session:
    """The robot, the person's controls, the dataset, and the optional learning pipeline."""

    def __init__(self, config: ServeConfig) -> None:
        self.config = config
        self.out = check_output_path(config.out, config.overwrite)
        policy, info = load_policy(config.policy)
        check_task(info, config.task)
        self.runner = PolicyRunner(policy)
        self.controls = Controls(hz=config.hz)
        self.reader = make_reader(config.readback, config.k, CHOSEN_GROUNDED)
        self.relabel_settings = RelabelConfig(**CHOSEN_GROUNDED, critic=page_relabel_critic(config.readback))
        self.user = HumanUser(self.controls, on_step=self._grab, reader=self.reader)
        self.corrections: list[dict] = []  # every read-back of the session, with its episode
        self.saved: list[dict] = []  # every saved episode: index, steps, stops, success
        self.display = None  # olaf.envs.display.Display, built with the environment
        from olaf.users import speech

        self.speech = speech.available()  # (ok, why not)
        self.speech_prompt = None
        if config.speech_prompt:
            from olaf.envs import TASKS

            cls = TASKS.load(config.task)
            self.speech_prompt = speech.domain_prompt(
                [cls.object_noun, *cls.landmark_aliases, *(obj for obj, _ in cls.stage_goals.values())])
        self.env = None
        self.error = ""
        self.built = threading.Event()
        self.episodes = 0
        self.frame, self.frame_id = png(np.zeros((84, 84, 3), np.uint8), 4), 0
        self.driver: str | None = None
        self.driver_seen = 0.0
        self.pipeline = ""
        self.videos: dict[str, Path] = {}  # name -> MP4 of the retrained policy's rollouts
        self._lock = threading.Lock()
        self.thread = threading.Thread(target=self._loop, daemon=True)

    def _grab(self, env) -> None:
        if self.display is not None:
            self.display.submit(env)
        image = env.obs.get("agentview_image")
        if image is not None:
            encoded = png(np.ascontiguousarray(image), 4)
            with self._lock:
                self.frame, self.frame_id = encoded, self.frame_id + 1

    def _loop(self) -> None:
        # The environment (and its GL context, for the camera) lives in this thread.
        attrs = {INTERACT_ATTR: {"task": self.config.task, "user": "browser", "policy": self.config.policy,
                                 "k": self.config.k}}
        stack = contextlib.ExitStack()  # closes the dataset, then the environment
        try:
            self.env = stack.enter_context(contextlib.closing(make_env(EnvConfig(task=self.config.task,
                                                                                 cameras=True))))
            rec = stack.enter_context(recording(self.out, self.env.env_args(), attrs,
                                                overwrite=self.config.overwrite, progress=False))
            if self.config.display:
                from olaf.envs.display import Display

                self.display = Display(self.env, size=self.config.display, max_fps=self.config.hz or 20.0)
                stack.callback(self.display.close)
        except Exception as exc:
            stack.close()
            self.error = f"could not start the robot: {exc}"
            self.built.set()
            return
        self.built.set()
        if self.reader is not None:
            self.reader.warm()  # the embedded model loads while the person watches the first episode
        with stack:
            try:
                while not self.controls.quit:
                    seed = interaction_seed(self.config.seed, self.episodes, page=True)
                    episode = run_interaction_episode(self.env, self.runner, self.user, seed, k=self.config.k,
                                                      max_stops=self.config.max_stops)
                    episode.attrs["user"] = "browser"
                    rec.add(episode)
                    with self._lock:
                        stops = len(episode.tables.get("corrections", {}).get("step", []))
                        self.saved.append({"episode": self.episodes, "steps": len(episode), "stops": stops,
                                           "success": bool(episode.attrs.get("success"))})
                        self.corrections += [{"episode": self.episodes, **r} for r in self.user.readbacks]
                        self.user.readbacks = []  # saved with the episode; the list shows them from here
                    self.episodes += 1
                    self.controls.set_status("saved")
            except Quit:
                pass
            except Exception as exc:  # shown on the page; finished episodes are already on disk
                self.error = f"the robot loop stopped: {exc}"

    # ----- driving -----
    def claim(self, driver: str | None) -> str:
        """The caller's driver id; raises if another connection drives."""
        with self._lock:
            now = time.monotonic()
            if self.driver and driver != self.driver and now - self.driver_seen < DRIVER_TIMEOUT:
                raise PermissionError("another connection drives this robot")
            if driver != self.driver or not self.driver:
                self.driver = secrets.token_hex(16)
            self.driver_seen = now
            return self.driver

    def state(self, driver: str | None) -> dict[str, Any]:
        with self._lock:
            if driver and driver == self.driver:
                self.driver_seen = time.monotonic()  # a driver who only watches is still driving
            other = bool(self.driver and driver != self.driver
                         and time.monotonic() - self.driver_seen < DRIVER_TIMEOUT)
            frame = self.frame_id
            history = self.corrections + [{"episode": self.episodes, **r} for r in self.user.readbacks]
            saved = list(self.saved)
        state = {**self.controls.snapshot(), "step": self.user.steps, "episodes": self.episodes, "frame": frame,
                 "driven_by_other": other, "pipeline": self.pipeline, "videos": sorted(self.videos),
                 "corrections": history, "saved": saved,
                 "display_fps": round(self.display.fps, 1) if self.display is not None else None,
                 "speech": {"available": self.speech[0], "why": self.speech[1]}}
        if self.error:
            state["status"] = f"error: {self.error}"
        return state

    def run_pipeline(self) -> None:
        """Relabel (the chosen grounded rule, read by :func:`page_relabel_critic`), retrain on demos +
        relabeled data, evaluate before and after."""
        from olaf.evaluate import evaluate
        from olaf.relabel import relabel
        from olaf.retrain import retrain_config
        from olaf.train import train

        if self.pipeline.startswith("running"):
            raise OlafError("the pipeline is already running")
        if self.episodes == 0:
            raise OlafError("no episodes yet: teach the robot first")
        demos = self.config.demos or str(Path(self.config.policy).parent / "demos.hdf5")
        if not Path(demos).exists():
            raise OlafError(f"demos not found at {demos} (start the server with --demos)")

        def work() -> None:
            if self.display is not None:
                self.display.pause(True)  # the robot is idle meanwhile; leave the cores to the pipeline
            try:
                folder = self.out.with_name(self.out.stem + "_learned")
                folder.mkdir(exist_ok=True)
                settings = self.relabel_settings.resolved()
                self.pipeline = f"running: relabeling with the grounded rule, read by the {settings.critic} critic"
                relabeled = relabel(self.out, folder / "relabeled.hdf5", settings, overwrite=True, progress=False)
                self.pipeline = "running: retraining on demos + relabeled data"
                # the same architecture as the taught policy, from scratch, on the episodes so far (the
                # session's dataset is still being written, so it is marked incomplete)
                train(retrain_config(self.config.task, [demos, str(folder / "relabeled.hdf5")], like=self.config.policy,
                                     epochs=self.config.epochs, allow_incomplete=True, device=self.config.device),
                      folder / "policy", overwrite=True, progress=False)
                self.pipeline = "running: evaluating before and after"
                n = self.config.eval_n
                before = evaluate(self.config.policy, self.config.task, n=n, progress=False)
                after = evaluate(folder / "policy", self.config.task, n=n, progress=False, video_dir=folder / "videos")
                self.videos = {Path(v).name: Path(v) for v in after.videos}
                self.pipeline = (f"done: {relabeled.relabeled_steps} steps relabeled; success before "
                                 f"{before.successes}/{n}, after {after.successes}/{n} (policy and rollout videos "
                                 f"in {folder})")
            except Exception as exc:  # shown on the page, not lost in a thread
                self.pipeline = f"failed: {exc}"
            finally:
                if self.display is not None:
                    self.display.pause(False)

        self.pipeline = "running"
        threading.Thread(target=work, daemon=True).start()

    def close(self) -> None:
        self.controls.close()
        self.thread.join(timeout=30)


def make_handler(session: Session, token: str | None):
    class Handler(BaseHTTPRequestHandler):
        server_version = "olaf"
        timeout = CONNECTION_TIMEOUT  # a connection that goes silent (mid-request, or never asking) is closed

        def handle(self) -> None:
            try:
                super().handle()
            except (TimeoutError, ConnectionError):
                self.close_connection = True  # the client stalled or went away: nothing to answer

        def log_message(self, *args: Any) -> None:
            pass

        def _send(self, code: int, body: bytes, kind: str = "application/json") -> None:
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _speech(self, length: int, driver: str | None) -> None:
            """A push-to-talk recording -> its transcript (the page puts it in the correction box)."""
            from olaf.users.speech import MAX_BYTES, Transcriber

            if length > MAX_BYTES:
                return self._json(413, {"error": f"the recording is over {MAX_BYTES} bytes (at most about 15 s)"})
            audio = self.rfile.read(length)
            try:
                driver = session.claim(driver)
                result = Transcriber().transcribe(audio, session.speech_prompt)
            except PermissionError as exc:
                return self._json(409, {"error": str(exc)})
            except OlafError as exc:
                return self._json(400, {"error": str(exc), "driver": driver})
            return self._json(200, {"ok": True, "driver": driver, "text": result.text,
                                    "audio_seconds": round(result.audio_seconds, 2),
                                    "seconds": round(result.seconds, 2)})

        def _stream(self) -> None:
            """The display view as MJPEG: one long response, a part per new frame, until the page goes."""
            display = session.display
            if display is None:
                return self._json(404, {"error": "no display view (started with display off)"})
            self.send_response(200)
            self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={MJPEG_BOUNDARY}")
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            last = -1
            try:
                while not session.controls.quit:
                    frame, last = display.wait_frame(last, timeout=1.0)
                    if not frame:
                        continue
                    self.wfile.write(f"--{MJPEG_BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                                     f"Content-Length: {len(frame)}\r\n\r\n".encode() + frame + b"\r\n")
                    self.wfile.flush()
            except (BrokenPipeError, ConnectionResetError):
                pass  # the page went away

        def _json(self, code: int, data: dict) -> None:
            self._send(code, json.dumps(data).encode())

        def _authorized(self, query: dict) -> bool:
            if token is None:
                return True
            given = self.headers.get("Authorization", "").removeprefix("Bearer ").strip()
            given = given or query.get("token", [""])[0]
            return hmac.compare_digest(given.encode(), token.encode())

        def _foreign(self, method: str) -> str | None:
            """Why a request may come from another site (None: it does not). On loopback the Host
            must be a loopback name (DNS rebinding); a state-changing request must be JSON (a
            cross-site form or text/plain post cannot be) and, if it has an Origin, from this host."""
            host = self.headers.get("Host", "")
            if token is None and urlparse(f"//{host}").hostname not in LOOPBACK_NAMES:
                return f"Host {host!r} is not this server"
            if method == "POST":
                kind = self.headers.get("Content-Type", "").split(";")[0].strip().lower()
                # audio/* is no more a cross-site "simple" request than JSON is (both need a preflight)
                wanted = "audio/*" if urlparse(self.path).path == "/api/speech" else "application/json"
                if not (kind.startswith("audio/") if wanted == "audio/*" else kind == wanted):
                    return f"this request must be {wanted}"
                origin = self.headers.get("Origin")
                if origin is not None and urlparse(origin).netloc != host:
                    return f"Origin {origin!r} is not this page"
            return None

        def _route(self, method: str) -> None:
            url = urlparse(self.path)
            query = parse_qs(url.query)
            foreign = self._foreign(method)
            if foreign:
                return self._json(403, {"error": foreign})
            if not self._authorized(query):
                return self._json(401, {"error": "missing or wrong token"})
            driver = self.headers.get("X-Olaf-Driver") or None
            if method == "GET":
                if url.path == "/":
                    return self._send(200, PAGE.read_bytes(), "text/html; charset=utf-8")
                if url.path == "/api/state":
                    return self._json(200, session.state(driver))
                if url.path == "/api/frame.png":
                    return self._send(200, session.frame, "image/png")
                if url.path == "/api/display.jpg":
                    if session.display is None or not session.display.frame_id:
                        return self._json(404, {"error": "no display view (off, or not rendered yet)"})
                    return self._send(200, session.display.jpeg()[0], "image/jpeg")
                if url.path == "/api/stream.mjpg":
                    return self._stream()
                if url.path == "/api/video":  # only the files the pipeline wrote, by name
                    path = session.videos.get(query.get("name", [""])[0])
                    if path is None or not path.exists():
                        return self._json(404, {"error": "no such video"})
                    return self._send(200, path.read_bytes(), "video/mp4")
                return self._json(404, {"error": f"no such page {url.path}"})
            try:
                length = int(self.headers.get("Content-Length") or 0)
            except ValueError:
                length = -1
            if length < 0:
                return self._json(400, {"error": "Content-Length must be a whole number >= 0"})
            if url.path == "/api/speech":
                return self._speech(length, driver)
            if length > MAX_BODY:
                return self._json(413, {"error": f"request body over {MAX_BODY} bytes"})
            try:
                body = json.loads(self.rfile.read(length) or b"{}")
                if not isinstance(body, dict):
                    raise ValueError
            except (ValueError, RecursionError):
                return self._json(400, {"error": "the request body must be a JSON object"})
            actions = {"/api/start": lambda: session.controls.start(),
                       "/api/stop": lambda: session.controls.stop(),
                       "/api/correct": lambda: session.controls.correct(body.get("text", ""),
                                                                         bool(body.get("take_over")),
                                                                         bool(body.get("confirm"))),
                       "/api/confirm": lambda: session.controls.confirm(body.get("take_over")),
                       "/api/keys": lambda: session.controls.keys(body.get("pressed", []),
                                                                  body.get("gripper_closed")),
                       "/api/release": lambda: session.controls.release(),
                       "/api/pipeline": session.run_pipeline}
            if url.path not in actions:
                return self._json(404, {"error": f"no such action {url.path}"})
            try:
                try:
                    driver = session.claim(driver)
                except PermissionError:
                    if url.path != "/api/stop":
                        raise
                done = actions[url.path]()  # Stop is honoured from any page of the session, driver or not
            except PermissionError as exc:
                return self._json(409, {"error": str(exc)})
            except OlafError as exc:
                return self._json(400, {"error": str(exc), "driver": driver})
            extra = {"stopped": bool(done)} if url.path == "/api/stop" else {}
            return self._json(200, {"ok": True, "driver": driver, **extra, **session.state(driver)})

        def do_GET(self) -> None:  # noqa: N802
            self._route("GET")

        def do_POST(self) -> None:  # noqa: N802
            self._route("POST")

    return Handler


def serve(config: ServeConfig, ready: threading.Event | None = None) -> None:
    token = config.token or os.environ.get("OLAF_SERVE_TOKEN") or None
    if not is_loopback(config.host) and not token:
        raise OlafError(f"serving on {config.host} (not loopback) needs a token: --token or OLAF_SERVE_TOKEN")
    # Bind first: a busy port must fail before the output is opened (or an existing one replaced).
    httpd = ThreadingHTTPServer((config.host, config.port), BaseHTTPRequestHandler, bind_and_activate=False)
    try:
        httpd.server_bind()
        httpd.server_activate()
    except OSError as exc:
        httpd.server_close()
        raise OlafError(f"cannot serve on {config.host}:{config.port}: {exc.strerror or exc}") from None
    try:
        session = Session(config)
    except BaseException:
        httpd.server_close()
        raise
    session.thread.start()
    session.built.wait()
    if session.error:
        httpd.server_close()
        raise OlafError(session.error)
    httpd.RequestHandlerClass = make_handler(session, token)
    url = f"http://{config.host}:{httpd.server_address[1]}/"
    try:
        # SIGTERM ends the session as Ctrl-C does: the episodes are folded and reported. The handler is
        # in place before the address is printed, so a signal sent as soon as it is read is caught.
        with stop_on_sigterm():
            print(f"olaf serve: {url}{'?token=...' if token else ''}  (Ctrl-C to stop; episodes go to {session.out})",
                  flush=True)
            if ready is not None:
                ready.server = httpd  # type: ignore[attr-defined]
                ready.set()
            httpd.serve_forever()
    except (KeyboardInterrupt, Terminated):
        pass
    finally:
        httpd.server_close()
        session.close()
        print(f"saved {session.episodes} episodes to {session.out}")


