"""A local HTTP server that answers like the OpenAI chat completions API, from a script.

Each scripted reply is one of: a string (the message content), ("status", code, retry_after[,
body]), ("sleep", seconds, content) (answer late: a client timeout), ("raw", bytes) (a body that
is not a chat completion), ("drip", seconds_per_byte, content) (a valid answer sent one byte at
a time). When the script runs out, ``default`` answers.
"""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


class FakeOpenAI:
    def __init__(self, script: list[Any] | None = None, default: Any = '{"action": 0}') -> None:
        self.script = list(script or [])
        self.default = default
        self.requests: list[dict[str, Any]] = []
        self.headers: list[dict[str, str]] = []
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: Any) -> None:
                pass

            def do_POST(self) -> None:  # noqa: N802
                length = int(self.headers.get("Content-Length", 0))
                body = json.loads(self.rfile.read(length))
                server.requests.append(body)
                server.headers.append(dict(self.headers))
                reply = server.script.pop(0) if server.script else server.default
                if callable(reply):
                    reply = reply(body)
                if isinstance(reply, tuple) and reply[0] == "status":
                    self.send_response(reply[1])
                    if len(reply) > 2 and reply[2] is not None:
                        self.send_header("Retry-After", str(reply[2]))
                    self.end_headers()
                    self.wfile.write(reply[3] if len(reply) > 3 else b'{"error": {"message": "scripted"}}')
                    return
                if isinstance(reply, tuple) and reply[0] == "sleep":
                    time.sleep(reply[1])
                    reply = reply[2]
                drip = None
                if isinstance(reply, tuple) and reply[0] == "drip":  # a valid answer, a byte at a time
                    drip, reply = reply[1], reply[2]
                if isinstance(reply, tuple) and reply[0] == "raw":
                    payload = reply[1]
                else:
                    payload = json.dumps({"choices": [{"message": {"role": "assistant", "content": reply}}],
                                          "usage": {"prompt_tokens": 100, "completion_tokens": 10}}).encode()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(payload)))
                self.end_headers()
                try:
                    if drip is None:
                        self.wfile.write(payload)
                    else:
                        for i in range(len(payload)):
                            self.wfile.write(payload[i:i + 1])
                            self.wfile.flush()
                            time.sleep(drip)
                except (BrokenPipeError, ConnectionResetError):
                    pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    def __enter__(self) -> FakeOpenAI:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
