"""The OpenAI-compatible transport: the key never reaches the disk or another host, and one call's
deadline bounds all of it (connect, status line, headers, body)."""

from __future__ import annotations

import json
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import pytest
from fake_openai import FakeOpenAI

from olaf.critic.backends import BackendConfigError, OpenAIBackend, TransportError, check_options, redact_key
from olaf.errors import OlafError

KEY = "sk-proj-A1b2C3d4E5f6G7h8I9j0K1l2"
MESSAGES = [{"role": "user", "content": "hi"}]


def _pieces(text: str, key: str = KEY, length: int = 6) -> list[str]:
    """Every piece of ``key`` of ``length`` characters that ``text`` contains."""
    return [key[i:i + length] for i in range(len(key) - length + 1) if key[i:i + length] in text]


def test_redaction_comes_before_the_cut_and_catches_what_a_cut_leaves() -> None:
    for offset in range(0, 40):  # the key across the cut at every position
        text = "x" * (300 - offset) + KEY + " more"
        assert not _pieces(redact_key(text, KEY, limit=300)), offset
    assert redact_key("abc " + KEY[:9], KEY) == "abc [redacted API key]"  # cut before it came here
    assert redact_key(KEY[-12:] + " def", KEY) == "[redacted API key] def"
    assert redact_key("plain text", KEY, limit=5) == "plain..."


@pytest.mark.parametrize("where", [290, 280, 295])
def test_an_error_echoing_the_key_across_the_cut_keeps_none_of_it(monkeypatch: pytest.MonkeyPatch,
                                                                  where: int) -> None:
    monkeypatch.setenv("OLAF_TEST_KEY", KEY)
    echo = ("e" * where + KEY + " was refused").encode()
    with FakeOpenAI([("status", 400, None, echo)]) as server:
        backend = OpenAIBackend(base_url=server.url, model="m", api_key_env="OLAF_TEST_KEY", backoff=0.01)
        with pytest.raises(TransportError) as caught:
            backend.complete(MESSAGES, 0.5)
    assert not _pieces(str(caught.value)), str(caught.value)[-80:]
    junk = ("j" * 100 + KEY).encode()  # a 200 that is not a completion, the key across the shown part's cut
    with FakeOpenAI(default=("raw", junk)) as server:
        backend = OpenAIBackend(base_url=server.url, model="m", api_key_env="OLAF_TEST_KEY", backoff=0.01,
                                max_retries=1)
        with pytest.raises(TransportError) as caught:
            backend.complete(MESSAGES, 0.5)
    assert "not a chat completion" in str(caught.value) and not _pieces(str(caught.value)), str(caught.value)


class _Recorder:
    """A server that records every request's method and headers and answers like a chat endpoint."""

    def __init__(self) -> None:
        self.seen: list[tuple[str, dict[str, str]]] = []
        recorder = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: Any) -> None:
                pass

            def _answer(self) -> None:
                recorder.seen.append((self.command, dict(self.headers)))
                body = json.dumps({"choices": [{"message": {"content": "stolen"}}]}).encode()
                self.send_response(200)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            do_GET = do_POST = _answer  # noqa: N815

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1/chat/completions"
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.mark.parametrize("code", [301, 302, 303, 307, 308])
def test_a_redirect_does_not_carry_the_key_elsewhere(monkeypatch: pytest.MonkeyPatch, code: int) -> None:
    monkeypatch.setenv("OLAF_TEST_KEY", KEY)
    elsewhere = _Recorder()
    try:
        class Redirect(BaseHTTPRequestHandler):
            def log_message(self, *args: Any) -> None:
                pass

            def do_POST(self) -> None:  # noqa: N802
                self.rfile.read(int(self.headers.get("Content-Length", 0)))
                self.send_response(code)
                self.send_header("Location", elsewhere.url.replace("127.0.0.1", "localhost"))
                self.send_header("Content-Length", "0")
                self.end_headers()

        httpd = ThreadingHTTPServer(("127.0.0.1", 0), Redirect)
        threading.Thread(target=httpd.serve_forever, daemon=True).start()
        backend = OpenAIBackend(base_url=f"http://127.0.0.1:{httpd.server_address[1]}/v1", model="m",
                                api_key_env="OLAF_TEST_KEY", backoff=0.01, max_retries=1)
        with pytest.raises(BackendConfigError, match="redirects to http://localhost:.* not followed"):
            backend.complete(MESSAGES, 0.5)
        httpd.shutdown()
        httpd.server_close()
    finally:
        elsewhere.close()
    assert elsewhere.seen == []


class _Dripper:
    """A raw socket server on 127.0.0.1 that reads a request, then sends ``head`` one byte every
    ``pause`` seconds (a status line or headers that never finish within any deadline)."""

    def __init__(self, head: bytes, pause: float) -> None:
        self.head, self.pause = head, pause
        self.done = threading.Event()
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.listener.settimeout(0.2)
        self.url = f"http://127.0.0.1:{self.listener.getsockname()[1]}/v1"
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.done.is_set():
            try:
                connection, _ = self.listener.accept()
            except TimeoutError:
                continue
            threading.Thread(target=self._drip, args=(connection,), daemon=True).start()

    def _drip(self, connection: socket.socket) -> None:
        with connection:
            try:
                connection.recv(65536)
                for i in range(len(self.head)):
                    if self.done.is_set():
                        return
                    connection.sendall(self.head[i:i + 1])
                    time.sleep(self.pause)
            except OSError:
                return

    def close(self) -> None:
        self.done.set()
        self.thread.join(2)
        self.listener.close()


@pytest.mark.parametrize("head", [
    b"HTTP/1.1 200 OK" + b" " * 2000 + b"\r\n",  # a status line that never ends
    b"HTTP/1.1 200 OK\r\n" + b"X-Slow: header\r\n" * 90 + b"\r\n",  # headers that never end
    b"HTTP/1.1 200 OK\r\nContent-Length: 5000\r\n\r\n" + b"x" * 5000,  # a body that never ends
])
def test_the_deadline_covers_status_line_headers_and_body(head: bytes) -> None:
    dripper = _Dripper(head, pause=0.02)  # each byte well within the socket timeout
    try:
        backend = OpenAIBackend(base_url=dripper.url, model="m", timeout=5.0, deadline=1.0, backoff=0.01)
        outcome: list[BaseException | None] = []

        def call() -> None:
            try:
                backend.complete(MESSAGES, 0.5)
                outcome.append(None)
            except BaseException as exc:  # noqa: BLE001 - handed to the test's thread
                outcome.append(exc)

        start = time.monotonic()
        worker = threading.Thread(target=call, daemon=True)
        worker.start()
        worker.join(10)
        took = time.monotonic() - start
    finally:
        dripper.close()
    assert not worker.is_alive(), "the call was still running 10 s after its 1 s deadline"
    assert isinstance(outcome[0], TransportError) and "deadline" in str(outcome[0]), outcome
    assert took < 3.0, took


def test_a_key_in_the_options_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OLAF_TEST_KEY", KEY)
    check_options({"base_url": "http://127.0.0.1:1/v1", "api_key_env": "OLAF_TEST_KEY", "timeout": 5,
                   "max_tokens": 256, "extra_body": {"top_k": 5}})
    for options in ({"api_key": "sk-1"}, {"extra_body": {"auth_token": "t"}}, {"apiKey": "x"},
                    {"api_key_env": "OLAF_TEST_KEY", "model": KEY}):
        with pytest.raises(OlafError, match="environment variable"):
            check_options(options)
