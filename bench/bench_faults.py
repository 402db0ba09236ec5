"""A bad endpoint costs seconds, not hours: wall times against the fault server and a dead port.

Each figure is printed beside a reference measured in the same run on the same machine:

* one GOAT episode (``metanav eval``, embedded, 2 subtasks, small views) against the local fault
  server of ``tests/reasoning/conftest.py`` cycling through every fault (invalid Unicode, cut
  bodies, HTTP 200 error objects, unasked event streams, 2 MB answers, 5xx, drops, garbage, a slow
  answer) — vs the same episode against the same server answering cleanly;
* 10 scoring calls against a port where nothing listens, default settings (circuit breaker on) —
  vs 10 calls answered by the local server, and vs ONE call with the breaker off (the retry
  schedule every call paid before the breaker).

All with the default retry / backoff / breaker settings (``reasoning.*``), no model: the server on
127.0.0.1 answers at once. Run: ``.venv/bin/python bench/bench_faults.py`` (≈ 1 min on 2 cores).
"""

from __future__ import annotations

import contextlib
import http.server
import importlib.util
import io
import json
import os
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from metanav.cli import main
from metanav.reasoning.base import FrontierScoringRequest
from metanav.reasoning.config import ReasoningConfig
from metanav.reasoning.openai.backend import OpenAIBackend
from metanav.types import FrontierRegion, GoalType, Instruction

ROOT = Path(__file__).resolve().parents[1]
SMALL = [
    "sensor.width=64", "sensor.height=64", "sensor.initial_views=3", "agent.max_steps=5",
    "sim.goat_min_subtasks=2", "sim.goat_max_subtasks=2", "sim.min_rooms=4", "sim.max_rooms=5",
    "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20",
]


def fault_server_module() -> ModuleType:
    """The test suite's fault server (tests/reasoning/conftest.py), loaded by path."""
    path = ROOT / "tests" / "reasoning" / "conftest.py"
    spec = importlib.util.spec_from_file_location("metanav_fault_server", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@contextlib.contextmanager
def serving(fs: ModuleType) -> Iterator[Any]:
    state = fs.FakeServer()
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), fs._handler(state))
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


def dead_url() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"http://127.0.0.1:{port}/v1"


def goat_episode(fs: ModuleType, hostile: bool) -> dict[str, Any]:
    """Wall time (s) of one embedded GOAT episode through ``metanav eval``, and what the run recorded."""
    with serving(fs) as server, tempfile.TemporaryDirectory() as tmp:
        server.models = ["test-vlm"]
        server.cycle = list(fs.HOSTILE_CYCLE) if hostile else []
        server.responder = fs.hostile_answer
        out = Path(tmp) / "run"
        args = ["eval", "--benchmark", "goat", "--episodes", "1", "--out", str(out), "--no-progress",
                "--reasoning", "openai", "--model", "test-vlm", *SMALL,
                f"reasoning.base_url={server.base_url}", "reasoning.api_key_env=METANAV_BENCH_KEY"]
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            rc = main(args)
        wall = time.perf_counter() - t0
        records = [json.loads(line) for line in (out / "episodes.jsonl").read_text(encoding="utf-8").splitlines()]
        report = (out / "report.md").read_text(encoding="utf-8")
        images = sum(1 for body in server.requests for m in body["messages"] if isinstance(m["content"], list)
                     for p in m["content"] if p.get("type") == "image_url")
        return {
            "rc": rc, "wall_s": wall, "requests": server.count, "images": images,
            "calls": sum(sum(r["calls"].values()) for r in records),
            "fallbacks": sum(r["fallback_answers"] for r in records),
            "steps": sum(r["steps"] for r in records), "warning": "WARNING:" in report.split("## Headline")[0],
        }


def scoring_request() -> FrontierScoringRequest:
    frontiers = []
    for i in range(5):
        c = np.array([float(i), 0.0, 2.0])
        frontiers.append(FrontierRegion(i + 1, c, c - 0.5, c + 0.5, 60, c.copy()))
    goal = Instruction(GoalType.OBJECT, "bed", category="bed", episode_id="bench")
    return FrontierScoringRequest(goal, frontiers, [], agent_position=np.zeros(3))


def ten_calls(base_url: str, n: int = 10, **over: Any) -> tuple[float, int, int]:
    """Wall time (s) of ``n`` scoring calls, requests sent, calls that fell back."""
    cfg = ReasoningConfig(backend="openai", model="test-vlm", base_url=base_url, api_key_env="METANAV_BENCH_KEY", **over)
    backend = OpenAIBackend(cfg)
    req = scoring_request()
    t0 = time.perf_counter()
    results = [backend.score_frontiers(req) for _ in range(n)]
    wall = time.perf_counter() - t0
    backend.close()
    return wall, backend.requests_sent, sum(r.status == "fallback" for r in results)


def main_bench() -> None:
    os.environ.setdefault("METANAV_BENCH_KEY", "not-a-key")
    fs = fault_server_module()
    print("GOAT episode, embedded, 2 subtasks, ≤ 5 steps each, default reasoning.* settings")
    for label, hostile in (("fault server (every fault in turn)", True), ("reference: clean answers", False)):
        r = goat_episode(fs, hostile)
        print(f"  {label:38s} {r['wall_s']:6.1f} s  rc {r['rc']}  {r['steps']} steps  {r['calls']} calls  "
              f"{r['fallbacks']} fell back  {r['requests']} requests  {r['images']} images sent  "
              f"report warning: {r['warning']}")
    print("Scoring calls against a dead port (nothing listens on 127.0.0.1:<port>)")
    wall, sent, fell = ten_calls(dead_url())
    print(f"  10 calls, breaker on (default)         {wall:6.2f} s  {sent} requests  {fell} fell back")
    with serving(fs) as server:
        n = len(scoring_request().frontiers)
        server.responder = lambda body: json.dumps({"scores": [{"id": i + 1, "score": 0.5} for i in range(n)]})
        wall, sent, fell = ten_calls(server.base_url)
    print(f"  reference: 10 calls, live local server {wall:6.2f} s  {sent} requests  {fell} fell back")
    wall, sent, fell = ten_calls(dead_url(), n=1, breaker_failures=0)
    print(f"  reference: 1 call, breaker off         {wall:6.2f} s  {sent} requests  (the schedule every call paid before)")


if __name__ == "__main__":
    main_bench()
