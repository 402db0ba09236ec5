"""Reasoning benchmarks: parser throughput, response-cache latency, embedding latency, offline scoring.

Each figure is printed beside a reference measured in the same run on the same machine:

* parser — ``parse_frontier_scores`` on clean and on messy answers vs plain ``json.loads``;
* cache — a cached OpenAI-backend call vs the same call answered by a local HTTP server
  (127.0.0.1, no model: pure client + transport overhead, i.e. a lower bound of a real call);
* embeddings — MiniLM on a new text vs a cached text;
* offline scoring — one batched ``score_frontiers`` (20 frontiers, 100 objects) and one target check,
  vs the paper's 5.4 s per VLM call (Table 6; quoted, not measured here).

Run: ``.venv/bin/python bench/bench_reasoning.py`` (≈ 30 s on 2 shared cores).
"""

from __future__ import annotations

import http.server
import json
import os
import statistics
import tempfile
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from metanav.reasoning.base import FrontierScoringRequest, TargetCheckRequest
from metanav.reasoning.config import ReasoningConfig
from metanav.reasoning.offline.backend import OfflineBackend
from metanav.reasoning.offline.embedder import Embedder
from metanav.reasoning.openai.backend import OpenAIBackend
from metanav.reasoning.parsing import parse_frontier_scores
from metanav.types import FrontierRegion, GoalType, Instruction, MapObject

CATEGORIES = ["sofa", "tv", "bed", "nightstand", "toilet", "sink", "refrigerator", "stove", "chair", "dining table",
              "lamp", "plant", "bookshelf", "desk", "bathtub", "towel", "mirror", "cabinet", "rug", "picture"]


def timeit(fn: Callable[[], Any], repeat: int) -> float:
    """Median wall time per call in milliseconds."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(times)


def scene(n_frontiers: int = 20, n_objects: int = 100, seed: int = 0) -> tuple[list[FrontierRegion], list[MapObject]]:
    rng = np.random.default_rng(seed)
    frontiers = []
    for i in range(n_frontiers):
        c = np.array([rng.uniform(-10, 10), 0.0, rng.uniform(-10, 10)])
        frontiers.append(FrontierRegion(i + 1, c, c - 0.5, c + 0.5, int(rng.integers(10, 300)), c.copy()))
    objects = []
    for i in range(n_objects):
        c = np.array([rng.uniform(-10, 10), 0.5, rng.uniform(-10, 10)])
        objects.append(MapObject(i + 1, CATEGORIES[i % len(CATEGORIES)], 0.9, c, c - 0.4, c + 0.4))
    return frontiers, objects


def bench_parser() -> None:
    ids = list(range(1, 21))
    clean = json.dumps({"scores": [{"id": i, "score": round(i / 21, 3), "reason": "looks like a hallway"} for i in ids]})
    messy = "Sure! Here are my scores:\n```json\n" + clean.replace('"', "'").replace("}]", "},]") + "\n```\nLet me know."
    prose = "\n".join(f"Frontier {i}: {i / 21:.2f} because of the door" for i in ids)
    n = 300
    ref = timeit(lambda: json.loads(clean), n)
    for name, text in (("clean JSON", clean), ("fenced + single quotes", messy), ("prose lines", prose)):
        ms = timeit(lambda t=text: parse_frontier_scores(t, ids), n)
        print(f"parser  {name:24s} {ms * 1000:8.1f} µs/answer  ({1000 / ms:8.0f}/s)   json.loads: {ref * 1000:6.1f} µs")


class _Handler(http.server.BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    answer = "{}"

    def log_message(self, *args: Any) -> None:
        pass

    def do_POST(self) -> None:
        self.rfile.read(int(self.headers.get("content-length", 0)))
        body = json.dumps({
            "id": "b", "object": "chat.completion", "created": 0, "model": "m",
            "choices": [{"index": 0, "message": {"role": "assistant", "content": _Handler.answer}, "finish_reason": "stop"}],
            "usage": {"prompt_tokens": 1, "completion_tokens": 1, "total_tokens": 2},
        }).encode()
        self.send_response(200)
        self.send_header("content-type", "application/json")
        self.send_header("content-length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)


def bench_cache() -> None:
    frontiers, objects = scene()
    rng = np.random.default_rng(1)
    for f in frontiers[:12]:
        f.view = rng.integers(0, 255, size=(320, 320, 3), dtype=np.uint8)
    _Handler.answer = json.dumps({"scores": [{"id": f.region_id, "score": 0.5} for f in frontiers]})
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    os.environ.setdefault("METANAV_BENCH_KEY", "unused")
    goal = Instruction(GoalType.OBJECT, "couch", category="couch")
    with tempfile.TemporaryDirectory() as tmp:
        base = {"backend": "openai", "base_url": f"http://127.0.0.1:{httpd.server_address[1]}/v1",
                "api_key_env": "METANAV_BENCH_KEY", "cache_path": f"{tmp}/c.sqlite"}
        live = OpenAIBackend(ReasoningConfig(**base, cache_mode="off"))
        cached = OpenAIBackend(ReasoningConfig(**base, cache_mode="read-write"))
        req = FrontierScoringRequest(goal, frontiers, objects)
        cached.score_frontiers(req)  # fill
        encode_ms = timeit(lambda: live._image(frontiers[0].view), 20)
        live_ms = timeit(lambda: live.score_frontiers(req), 15)
        hit_ms = timeit(lambda: cached.score_frontiers(req), 15)
        sent = cached.requests_sent
        print(f"cache   scoring call, 20 frontiers + 12 views: cache hit {hit_ms:7.1f} ms  vs local server {live_ms:7.1f} ms"
              f"  (image encode {encode_ms:.1f} ms each; cache backend sent {sent} request)")
        live.close()
        cached.close()
    httpd.shutdown()
    httpd.server_close()


def bench_embeddings_and_offline() -> None:
    emb = Embedder.shared()
    t0 = time.perf_counter()
    emb.embed(["warm up"])
    print(f"embed   model load (once per process): {(time.perf_counter() - t0) * 1000:7.0f} ms")
    counter = iter(range(10**6))
    new_ms = timeit(lambda: emb.embed([f"a blue sofa number {next(counter)}"]), 20)
    hit_ms = timeit(lambda: emb.embed(["a blue sofa number 0"]), 200)
    print(f"embed   new text {new_ms:7.2f} ms   vs cached text {hit_ms * 1000:7.1f} µs")
    backend = OfflineBackend(ReasoningConfig(), emb)
    frontiers, objects = scene()
    goal = Instruction(GoalType.OBJECT, "couch", category="couch")
    req = FrontierScoringRequest(goal, frontiers, objects)
    score_ms = timeit(lambda: backend.score_frontiers(req), 20)
    check_ms = timeit(lambda: backend.check_target(TargetCheckRequest(goal, objects)), 20)
    desc = Instruction(GoalType.DESCRIPTION, "the blue sofa next to the lamp")
    desc_ms = timeit(lambda: backend.check_target(TargetCheckRequest(desc, objects)), 10)
    print(f"offline score_frontiers (20 f, 100 obj) {score_ms:6.1f} ms; target check object {check_ms:6.1f} ms, "
          f"description {desc_ms:6.1f} ms   vs paper GPT-4o call 5400 ms (Table 6)")


def main() -> None:
    bench_parser()
    bench_cache()
    bench_embeddings_and_offline()


if __name__ == "__main__":
    main()
