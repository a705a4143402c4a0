"""Chat backends for the LLM critic. ``openai``: any OpenAI-compatible endpoint (OpenAI, Azure,
vLLM, Ollama, llama.cpp's server), spoken to over plain HTTP (no SDK needed).

Configuration comes from arguments or the environment: ``OLAF_LLM_BASE_URL`` (or
``OPENAI_BASE_URL``, default https://api.openai.com/v1), ``OLAF_LLM_MODEL`` (default gpt-4o-mini)
and the key from the variable named by ``api_key_env`` (default ``OPENAI_API_KEY``; none needed
for a local server). The key is sent in the Authorization header and never logged, cached or
written anywhere: whatever the endpoint sends back has it blanked out before it is cut short, and
a redirect is not followed (it would carry the header to wherever it points). Transport failures
(timeouts, connection errors, 429 and 5xx, a body that is not a chat completion) are retried with
exponential backoff (honouring Retry-After); other HTTP errors fail at once with the server's
message. One call's deadline bounds all of it: connecting, the status line, the headers and the body.
"""

from __future__ import annotations

import http.client
import io
import json
import os
import random
import re
import socket
import time
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass, field
from typing import Any

from olaf.errors import OlafError

RETRY_STATUS = {408, 409, 429, 500, 502, 503, 504}
REDACTED = "[redacted API key]"
MIN_KEY_PIECE = 6  # a piece of the key this long, left at the edge of a cut text, is blanked out too
MAX_ERROR_BYTES = 65536  # of an error body read (then redacted, then cut to what a message shows)
SECRET_WORDS = frozenset({"key", "apikey", "token", "secret", "password", "passwd", "authorization", "bearer"})


def redact_key(text: str, key: str, limit: int | None = None) -> str:
    """``text`` with ``key`` blanked out, then cut to ``limit`` characters ("..." marks the cut);
    a prefix or suffix of the key (``MIN_KEY_PIECE`` characters or more) left at either end of the
    text by a cut, this one or an earlier one, is blanked out too."""
    if len(key) < 4:
        return text if limit is None or len(text) <= limit else text[:limit] + "..."
    text = text.replace(key, REDACTED)
    cut = limit is not None and len(text) > limit
    if cut:
        text = text[:limit]
    for n in range(min(len(key) - 1, len(text)), MIN_KEY_PIECE - 1, -1):
        if text.endswith(key[:n]):
            text = text[:-n] + REDACTED
            break
    for n in range(min(len(key) - 1, len(text)), MIN_KEY_PIECE - 1, -1):
        if text.startswith(key[-n:]):
            text = REDACTED + text[n:]
            break
    return text + "..." if cut else text


def check_options(options: dict[str, Any], where: str = "critic options") -> None:
    """Refuse backend options that carry a secret (a name like ``api_key``, or the key's value
    itself): options are saved beside results (config.json, dataset attributes), keys must not be."""

    def walk(value: Any, path: str) -> None:
        if isinstance(value, dict):
            for name, item in value.items():
                words = set(re.split(r"[^a-z0-9]+", str(name).lower()))
                if name != "api_key_env" and words & SECRET_WORDS:
                    raise OlafError(f"{where}: {path}{name} looks like a secret, and options are saved with the "
                                    "results; put the key in an environment variable and name that variable "
                                    "with api_key_env")
                walk(item, f"{path}{name}.")
        elif isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                walk(item, f"{path}{i}.")

    walk(options, "")
    env = options.get("api_key_env", "OPENAI_API_KEY") if isinstance(options, dict) else "OPENAI_API_KEY"
    key = os.environ.get(str(env), "")
    if len(key) >= MIN_KEY_PIECE and key in json.dumps(options, default=str):
        raise OlafError(f"{where} hold the API key itself (the value of ${env}), and options are saved with the "
                        "results; leave it in the environment variable only")


class _Late(Exception):
    """The call's deadline passed while waiting on the endpoint."""


class _DeadlineReader(io.RawIOBase):
    """A socket's input that waits no longer than the call's deadline, whatever the endpoint drips."""

    def __init__(self, sock: socket.socket, deadline: float, step: float) -> None:
        self.sock, self.deadline, self.step = sock, deadline, step
        self.raw = sock.makefile("rb", buffering=0)  # holds the socket open as long as this reader

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        left = self.deadline - time.monotonic()
        if left <= 0:
            raise _Late()
        self.sock.settimeout(min(self.step, left))
        try:
            return self.raw.readinto(buffer)
        except TimeoutError:
            if time.monotonic() >= self.deadline:
                raise _Late() from None
            raise

    def close(self) -> None:
        self.raw.close()
        super().close()


class _DeadlineSocket:
    """What ``http.client.HTTPResponse`` reads through: the socket, with the deadline on every wait."""

    def __init__(self, sock: socket.socket, deadline: float, step: float) -> None:
        self.sock, self.deadline, self.step = sock, deadline, step

    def makefile(self, mode: str = "rb", *args: Any, **kwargs: Any):
        return io.BufferedReader(_DeadlineReader(self.sock, self.deadline, self.step))


def _deadline_connection(base: type, deadline: float, step: float) -> type:
    """``base`` (HTTP or HTTPS connection) bound by ``deadline``: connecting, sending and every read."""

    class Connection(base):
        def connect(self) -> None:
            self.timeout = max(min(step, deadline - time.monotonic()), 0.001)
            super().connect()
            self.sock.settimeout(max(min(step, deadline - time.monotonic()), 0.001))

        @staticmethod
        def response_class(sock, *args: Any, **kwargs: Any) -> http.client.HTTPResponse:
            return http.client.HTTPResponse(_DeadlineSocket(sock, deadline, step), *args, **kwargs)

    return Connection


class _NoRedirect(urllib.request.HTTPRedirectHandler):
    """Redirects are answered, not followed: the request carries the API key."""

    def redirect_request(self, *args: Any, **kwargs: Any) -> None:
        return None


def _opener(deadline: float, step: float) -> urllib.request.OpenerDirector:
    class HTTP(urllib.request.HTTPHandler):
        def http_open(self, req):
            return self.do_open(_deadline_connection(http.client.HTTPConnection, deadline, step), req)

    class HTTPS(urllib.request.HTTPSHandler):
        def https_open(self, req):
            return self.do_open(_deadline_connection(http.client.HTTPSConnection, deadline, step), req,
                                context=self._context)

    return urllib.request.build_opener(HTTP, HTTPS, _NoRedirect)


class TransportError(OlafError):
    """The endpoint could not be reached, kept failing after the retries, or refused the request:
    this query fails (recorded as a failed relabel), the run goes on. ``retries``: how many were tried."""

    def __init__(self, message: str, retries: int = 0) -> None:
        super().__init__(message)
        self.retries = retries


class BackendConfigError(OlafError):
    """The endpoint says the configuration is wrong (bad key, unknown model, wrong URL): every
    query would fail, so the run stops with this message."""


FATAL_STATUS = {401: "the API key was refused (set it in the environment variable named by api_key_env)",
                403: "access denied for this key", 404: "no such endpoint or model"}


@dataclass
class Completion:
    text: str
    prompt_tokens: int = 0
    completion_tokens: int = 0
    retries: int = 0


@dataclass
class OpenAIBackend:
    base_url: str = ""
    model: str = ""
    api_key_env: str = "OPENAI_API_KEY"
    timeout: float = 60.0
    max_retries: int = 4
    backoff: float = 1.0  # seconds, doubled per retry (with jitter)
    max_tokens: int = 1024
    extra_body: dict[str, Any] = field(default_factory=dict)
    deadline: float = 120.0  # seconds for one call, retries and a slow (drip-fed) answer included
    max_response_bytes: int = 1_000_000  # an answer larger than this is refused, not stored
    run_deadline: float = 3600.0  # seconds of LLM time this backend may spend in one run
    max_run_bytes: int = 50_000_000  # bytes of answers it may read in one run

    def __post_init__(self) -> None:
        for name in ("timeout", "deadline", "max_response_bytes", "run_deadline", "max_run_bytes"):
            if not getattr(self, name) > 0:
                raise OlafError(f"openai critic option {name} must be > 0, got {getattr(self, name)}")
        self._spent_seconds = 0.0
        self._spent_bytes = 0
        self.base_url = (self.base_url or os.environ.get("OLAF_LLM_BASE_URL") or os.environ.get("OPENAI_BASE_URL")
                         or "https://api.openai.com/v1").rstrip("/")
        self.model = self.model or os.environ.get("OLAF_LLM_MODEL") or "gpt-4o-mini"
        if not self.base_url.startswith(("http://", "https://")):
            raise OlafError(f"LLM base URL must start with http:// or https://, got {self.base_url!r}")

    def redact(self, text: str, limit: int | None = None) -> str:
        """``text`` (anything the endpoint sent back) with the API key blanked out, then cut to
        ``limit`` characters (see :func:`redact_key`), so an endpoint that echoes it cannot get it
        into an error message, the audit log, the cache or a dataset."""
        return redact_key(text, os.environ.get(self.api_key_env, ""), limit)

    @property
    def model_id(self) -> str:
        return f"openai:{self.base_url}:{self.model}"

    def _headers(self) -> dict[str, str]:
        headers = {"Content-Type": "application/json"}
        key = os.environ.get(self.api_key_env, "")
        if key:
            headers["Authorization"] = f"Bearer {key}"
        return headers

    def complete(self, messages: list[dict[str, str]], temperature: float,
                 response_format: dict[str, Any] | None = None) -> Completion:
        body: dict[str, Any] = {"model": self.model, "messages": messages, "temperature": temperature,
                                "max_tokens": self.max_tokens, **self.extra_body}
        if response_format is not None:
            body["response_format"] = response_format
        data = json.dumps(body).encode()
        url = f"{self.base_url}/chat/completions"
        start = time.monotonic()
        try:
            return self._complete(url, data, start + min(self.deadline, self._run_seconds_left()))
        finally:
            self._spent_seconds += time.monotonic() - start

    def _run_seconds_left(self) -> float:
        left = self.run_deadline - self._spent_seconds
        if left <= 0 or self._spent_bytes >= self.max_run_bytes:
            raise TransportError(f"this run's LLM budget is spent ({self._spent_seconds:.0f} s of "
                                 f"{self.run_deadline:g} s, {self._spent_bytes} of {self.max_run_bytes} bytes): "
                                 "no more calls")
        return left

    def _late(self, url: str, attempt: int) -> TransportError:
        return TransportError(f"{url}: the answer was still arriving after the call's deadline "
                              f"({self.deadline:g} s)", retries=attempt)

    def _read(self, response: Any, deadline: float, url: str, attempt: int, cap: int | None = None) -> bytes:
        """The body, read in chunks against the call's deadline and the size caps (``cap``: read
        no more than that many bytes, and refuse nothing)."""
        chunks, size = [], 0
        while True:
            if time.monotonic() > deadline:
                raise self._late(url, attempt)
            try:
                chunk = response.read1(65536) if hasattr(response, "read1") else response.read(65536)
            except _Late:
                raise self._late(url, attempt) from None
            if not chunk:
                return b"".join(chunks)
            size += len(chunk)
            self._spent_bytes += len(chunk)
            chunks.append(chunk)
            if cap is not None and size >= cap:
                return b"".join(chunks)[:cap]
            if size > self.max_response_bytes or self._spent_bytes > self.max_run_bytes:
                raise TransportError(f"{url}: the answer is over {self.max_response_bytes} bytes (or the run's "
                                     f"{self.max_run_bytes}): refused", retries=attempt)

    def _complete(self, url: str, data: bytes, deadline: float) -> Completion:
        last, tried = "", 0
        for attempt in range(self.max_retries + 1):
            if attempt:
                pause = self._delay(attempt, last)
                if time.monotonic() + pause > deadline:
                    break
                time.sleep(pause)
            request = urllib.request.Request(url, data=data, headers=self._headers(), method="POST")
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            tried += 1
            try:
                with _opener(deadline, self.timeout).open(request, timeout=min(self.timeout, remaining)) as response:
                    payload = self._read(response, deadline, url, attempt)
            except urllib.error.HTTPError as exc:
                try:
                    body = self._read(exc, deadline, url, attempt, cap=MAX_ERROR_BYTES)
                except (OSError, http.client.HTTPException):
                    body = b""
                finally:
                    exc.close()
                detail = self.redact(body.decode(errors="replace"), limit=300)
                if 300 <= exc.code < 400:
                    where = urllib.parse.urlsplit(exc.headers.get("Location", "") if exc.headers else "")
                    raise BackendConfigError(
                        f"{url}: HTTP {exc.code}: the endpoint redirects to {where.scheme}://{where.netloc}"
                        f"{where.path}, which is not followed (the request carries the API key): set base_url "
                        "to the address it should use") from None
                if exc.code in FATAL_STATUS:
                    raise BackendConfigError(f"{url}: HTTP {exc.code}: {FATAL_STATUS[exc.code]}: {detail}") from None
                if exc.code in RETRY_STATUS:
                    last = f"HTTP {exc.code}"
                    self._retry_after = exc.headers.get("Retry-After") if exc.headers else None
                    continue
                raise TransportError(f"{url}: HTTP {exc.code}: {detail}", retries=attempt) from None
            except _Late:
                last = f"the endpoint was still answering at the call's deadline ({self.deadline:g} s)"
                break
            except (urllib.error.URLError, TimeoutError, ConnectionError, http.client.HTTPException) as exc:
                reason = getattr(exc, "reason", exc)
                if isinstance(reason, _Late):
                    last = f"the endpoint was still answering at the call's deadline ({self.deadline:g} s)"
                    break
                last = self.redact(f"{type(exc).__name__}: {reason}", limit=300)
                self._retry_after = None
                continue
            completion = self._parse(payload, attempt)
            if completion is not None:
                completion.text = self.redact(completion.text)
                return completion
            last = "a reply that is not a chat completion: " + self.redact(
                repr(payload[:MAX_ERROR_BYTES].decode(errors="replace")), limit=120)
            self._retry_after = None
        raise TransportError(f"{url}: gave up after {tried} attempts within the call's deadline of "
                             f"{self.deadline:g} s ({last})", retries=max(tried - 1, 0))

    _retry_after: str | None = None

    def _delay(self, attempt: int, last: str) -> float:
        if self._retry_after:
            try:
                return min(float(self._retry_after), 60.0)
            except ValueError:
                pass
        return self.backoff * 2 ** (attempt - 1) * (0.5 + random.random() / 2)

    @staticmethod
    def _parse(payload: bytes, retries: int) -> Completion | None:
        try:
            reply = json.loads(payload)
            text = reply["choices"][0]["message"]["content"]
            usage = reply.get("usage") or {}
        except (json.JSONDecodeError, KeyError, IndexError, TypeError, AttributeError):
            return None
        return Completion(text=text if isinstance(text, str) else "", prompt_tokens=int(usage.get("prompt_tokens", 0)),
                          completion_tokens=int(usage.get("completion_tokens", 0)), retries=retries)
