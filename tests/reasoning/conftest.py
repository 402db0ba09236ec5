"""A local chat-completions server (127.0.0.1, http.server in a thread) with injectable faults.

The server speaks the OpenAI wire format well enough for the real ``openai`` client: POST
``/v1/chat/completions`` → a ``chat.completion`` JSON. Each request pops the next scripted action
(``ok``, ``status``, ``slow``, ``drop``, ``garbage``, and the hostile ones: ``raw`` bytes such as
invalid UTF-8 or lone-surrogate escapes, ``cut`` — a body cut off mid-way, ``error200`` — HTTP 200
carrying an ``error`` object, ``stream`` — an event stream nobody asked for, ``huge`` — a 2 MB
answer); with the script empty, ``cycle`` (a list of actions, taken in turn) or else
``responder(body)`` answers. ``models`` (when set) is what GET ``/v1/models`` lists and the only
models POST accepts (others get 404). Every request body is recorded (decoded JSON) so tests can
inspect messages and images.
"""

from __future__ import annotations

import http.server
import json
import re
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from metanav.types import FrontierRegion, GoalType, Instruction, MapObject


def completion(content: str, prompt_tokens: int = 11, completion_tokens: int = 7) -> dict[str, Any]:
    return {
        "id": "chatcmpl-test",
        "object": "chat.completion",
        "created": 0,
        "model": "test-model",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": prompt_tokens, "completion_tokens": completion_tokens, "total_tokens": prompt_tokens + completion_tokens},
    }


@dataclass
class FakeServer:
    port: int = 0
    script: deque = field(default_factory=deque)
    requests: list[dict[str, Any]] = field(default_factory=list)
    headers: list[dict[str, str]] = field(default_factory=list)
    responder: Callable[[dict[str, Any]], str] | None = None
    reject_json_mode: bool = False  # answer 400 to requests with response_format (old servers)
    cycle: list = field(default_factory=list)  # actions taken in turn once the script is empty
    models: list[str] | None = None  # served models (None: any name, no /models listing)
    listing: list[str] | None = None  # what /models lists when it differs from `models` (llama.cpp)
    lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/v1"

    def push(self, *actions: tuple) -> None:
        self.script.extend(actions)

    @property
    def count(self) -> int:
        return len(self.requests)


def _handler(server: FakeServer) -> type:
    class Handler(http.server.BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, *args: Any) -> None:  # keep test output clean
            pass

        def _send(self, code: int, body: bytes, ctype: str = "application/json", extra: dict | None = None) -> None:
            self.send_response(code)
            self.send_header("content-type", ctype)
            self.send_header("content-length", str(len(body)))
            for k, v in (extra or {}).items():
                self.send_header(k, v)
            self.end_headers()
            self.wfile.write(body)

        def do_GET(self) -> None:
            listed = server.listing if server.listing is not None else server.models
            if not self.path.rstrip("/").endswith("/models") or listed is None:
                self._send(404, json.dumps({"error": {"message": "not found", "code": 404}}).encode())
                return
            data = [{"id": m, "object": "model", "created": 0, "owned_by": "test"} for m in listed]
            self._send(200, json.dumps({"object": "list", "data": data}).encode())

        def do_POST(self) -> None:
            length = int(self.headers.get("content-length", 0))
            body = json.loads(self.rfile.read(length) or b"{}")
            with server.lock:
                server.requests.append(body)
                server.headers.append({k.lower(): v for k, v in self.headers.items()})
                if server.script:
                    action = server.script.popleft()
                elif server.cycle:
                    action = server.cycle[(len(server.requests) - 1) % len(server.cycle)]
                else:
                    action = ("auto",)
                if server.reject_json_mode and "response_format" in body:
                    action = ("status", 400)
                if server.models is not None and body.get("model") not in server.models:
                    action = ("status", 404)
            try:
                self._act(action, body)
            except (BrokenPipeError, ConnectionResetError):
                pass  # the client gave up (timeout test): nothing to do

        def _act(self, action: tuple, body: dict[str, Any]) -> None:
            kind = action[0]
            if kind == "auto":
                text = server.responder(body) if server.responder else "{}"
                self._send(200, json.dumps(completion(text)).encode())
            elif kind == "ok":
                self._send(200, json.dumps(completion(action[1])).encode())
            elif kind == "status":
                code, headers = action[1], (action[2] if len(action) > 2 else {})
                err = {"error": {"message": f"injected {code}", "type": "test", "code": code}}
                self._send(code, json.dumps(err).encode(), extra=headers)
            elif kind == "slow":
                time.sleep(action[1])
                self._send(200, json.dumps(completion(action[2] if len(action) > 2 else "{}")).encode())
            elif kind == "drop":
                self.close_connection = True
                self.connection.shutdown(2)
            elif kind == "garbage":
                self._send(200, b"<html>definitely not json", ctype="application/json")
            elif kind == "empty_choices":
                self._send(200, json.dumps({**completion(""), "choices": []}).encode())
            elif kind == "raw":  # ("raw", bytes[, content type]): any body, e.g. invalid UTF-8
                self._send(200, action[1], ctype=action[2] if len(action) > 2 else "application/json")
            elif kind == "cut":  # ("cut", text): announce the whole completion, send half, hang up
                full = json.dumps(completion(action[1])).encode()
                self.send_response(200)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(full)))
                self.end_headers()
                self.wfile.write(full[: len(full) // 2])
                self.wfile.flush()
                self.close_connection = True
                self.connection.shutdown(2)
            elif kind == "half_json":  # ("half_json", text): a complete HTTP body holding half a JSON
                full = json.dumps(completion(action[1])).encode()
                self._send(200, full[: len(full) // 2])
            elif kind == "error200":  # ("error200", code, message): HTTP 200 with an error object
                err = {"error": {"message": action[2], "type": "server_error", "code": action[1]}}
                self._send(200, json.dumps(err).encode())
            elif kind == "stream":  # ("stream", text): server-sent events although stream was not asked
                pieces = [action[1][i : i + 7] for i in range(0, len(action[1]), 7)]
                events = [{"id": "c", "object": "chat.completion.chunk", "choices": [{"index": 0, "delta": {"content": p}}]}
                          for p in pieces]
                sse = "".join(f"data: {json.dumps(e)}\n\n" for e in events) + "data: [DONE]\n\n"
                self._send(200, sse.encode(), ctype="text/event-stream")
            elif kind == "huge":  # ("huge", prefix, n_bytes): an answer of prefix + n_bytes of filler
                self._send(200, json.dumps(completion(action[1] + "x" * int(action[2]))).encode())
            else:
                raise ValueError(f"unknown scripted action {kind!r}")

    return Handler


@pytest.fixture
def fake_server():
    state = FakeServer()
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _handler(state))
    httpd.daemon_threads = True
    state.port = httpd.server_address[1]
    thread = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    try:
        yield state
    finally:
        httpd.shutdown()
        httpd.server_close()
        thread.join(timeout=5)


_FRONTIER_LINE = re.compile(r"frontier (\d+):")

# One of every fault the server can inject, taken in turn with plausible answers between them.
HOSTILE_CYCLE: list[tuple] = [
    ("auto",),
    ("raw", (b'{"choices": [{"index": 0, "message": {"role": "assistant", "content": "{\\"found\\": false, '
             b'\\"reason\\": \\"\xff\xfe \\\\ud800\\"}"}}]}')),
    ("cut", "{}"),
    ("error200", 503, "model overloaded"),
    ("auto",),
    ("stream", '{"found": false, "confidence": 0.1}'),
    ("huge", "", 2_000_000),
    ("status", 500),
    ("auto",),
    ("drop",),
    ("garbage",),
    ("half_json", "{}"),
    ("auto",),
    ("slow", 0.6, "{}"),
    ("empty_choices",),
]


def hostile_answer(body: dict[str, Any]) -> str:
    """A usable answer for any MetaNav call, laced with what used to poison runs (a lone surrogate
    escape, NUL) in the free-text fields that reach later prompts."""
    text = json.dumps(body)
    if "score every frontier" in text:
        ids = sorted({int(i) for i in _FRONTIER_LINE.findall(text)})
        return json.dumps({"scores": [{"id": i, "score": 0.3 + 0.1 * (k % 5), "reason": "r"} for k, i in enumerate(ids)]})
    poison = "stuck \\ud800 here\\u0000"
    return ('{"found": false, "confidence": 0.2, "summary": "' + poison + '", "avoid": ["' + poison + '"], '
            '"try": ["frontier 1"], "evidence": "' + poison + '", "answer": "' + poison + '"}')


@pytest.fixture
def hostile():
    """The fault cycle and the poisoned answerer above (importlib mode cannot import conftest by name)."""
    from types import SimpleNamespace

    return SimpleNamespace(cycle=list(HOSTILE_CYCLE), answer=hostile_answer)


@pytest.fixture
def dead_url() -> str:
    """A base URL on 127.0.0.1 where nothing listens (the port was just bound and released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"http://127.0.0.1:{port}/v1"


# ---------------------------------------------------------------------------- small real inputs


def make_object(oid: int, category: str, x: float, z: float, color: tuple[int, int, int] = (0, 0, 0), description: str = "") -> MapObject:
    c = np.array([x, 0.5, z])
    return MapObject(oid, category, 0.9, c, c - 0.4, c + 0.4, num_detections=3, mean_color=color, description=description)


def make_frontier(fid: int, x: float, z: float, voxels: int = 60, view: np.ndarray | None = None) -> FrontierRegion:
    c = np.array([x, 0.0, z])
    half = np.array([0.5, 0.0, 0.5])
    return FrontierRegion(fid, c, c - half, c + half, voxels, c.copy(), view=view)


def object_goal(category: str) -> Instruction:
    return Instruction(GoalType.OBJECT, category, category=category)


def living_scene() -> tuple[list[MapObject], list[FrontierRegion]]:
    """Four rooms' worth of mapped objects, one frontier beside each group, one frontier in the open."""
    objects = [
        make_object(1, "sofa", 5.0, 5.0, (40, 70, 200)),
        make_object(2, "tv", 5.6, 6.0),
        make_object(3, "toilet", -5.0, 5.0),
        make_object(4, "sink", -5.5, 5.6),
        make_object(5, "bed", 0.0, -6.0),
        make_object(6, "nightstand", 0.6, -6.6),
        make_object(7, "refrigerator", -8.0, -3.0),
        make_object(8, "kitchen counter", -8.6, -3.6),
    ]
    frontiers = [
        make_frontier(1, 5.0, 4.0),
        make_frontier(2, -5.0, 4.0),
        make_frontier(3, 0.0, -5.0),
        make_frontier(4, 10.0, 10.0),
        make_frontier(5, -8.0, -2.4),
    ]
    return objects, frontiers


@pytest.fixture
def kit():
    """The helpers above, for test modules (importlib mode cannot import conftest by name)."""
    from types import SimpleNamespace

    return SimpleNamespace(
        make_object=make_object,
        make_frontier=make_frontier,
        object_goal=object_goal,
        living_scene=living_scene,
        completion=completion,
    )
