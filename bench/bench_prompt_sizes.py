"""Input size of every model call MetaNav would send to GPT-4o, measured on an embedded GOAT episode.

The cost of a real run is calls × tokens (docs/reproducing.md §5). The harness measures calls; this
measures what one call carries. It runs an embedded GOAT episode with the offline backend deciding
(so the episode behaves like the default run) and, at each call, also has the OpenAI backend build the
exact request it would send — captured by a stand-in client, never sent anywhere. For each call kind
it prints the mean prompt text length, images per call, and an input-token estimate:
text chars / 4 (a typical English/JSON ratio for GPT tokenizers; only the endpoint's usage report is
exact) + 255 tokens per 360×360 image (GPT-4o: one 512-px tile at high detail, 85 + 170). Output
tokens are bounded by ``reasoning.max_completion_tokens``.

    python bench/bench_prompt_sizes.py            # ~2–4 min on two shared cores
"""

from __future__ import annotations

import json
import logging
import statistics
import sys
import tempfile
from collections import defaultdict
from types import SimpleNamespace
from typing import Any, ClassVar

from metanav.config import load_config
from metanav.evaluation.run.harness import DefaultFactory, run_evaluation
from metanav.reasoning.offline.backend import OfflineBackend
from metanav.reasoning.openai.backend import OpenAIBackend

TOKENS_PER_IMAGE = 255  # GPT-4o, 360x360 image, high detail: 85 base + 170 for one 512-px tile
CHARS_PER_TOKEN = 4.0


class CapturingClient:
    """Has the shape of ``openai.OpenAI().chat.completions``; records requests, answers ``{}``."""

    def __init__(self) -> None:
        self.kind = "?"
        self.sizes: dict[str, list[tuple[int, int]]] = defaultdict(list)
        # the backend reads the raw HTTP response (headers and body bytes) to classify what came back
        raw = SimpleNamespace(create=self._create)
        self.chat = SimpleNamespace(completions=SimpleNamespace(create=self._create, with_raw_response=raw))

    def _create(self, messages: list[dict[str, Any]], **_: Any) -> Any:
        chars, images = 0, 0
        for m in messages:
            content = m["content"]
            parts = [{"type": "text", "text": content}] if isinstance(content, str) else content
            for part in parts:
                if part["type"] == "text":
                    chars += len(part["text"])
                else:
                    images += 1
        self.sizes[self.kind].append((chars, images))
        body = {"id": "sizing", "object": "chat.completion", "usage": None,
                "choices": [{"index": 0, "finish_reason": "stop", "message": {"role": "assistant", "content": "{}"}}]}
        return SimpleNamespace(headers={"content-type": "application/json"},
                               http_response=SimpleNamespace(content=json.dumps(body).encode("utf-8")))


class SizingBackend:
    """Offline backend for decisions; the OpenAI backend builds (and the client records) each request."""

    def __init__(self, config: Any) -> None:
        self.offline = OfflineBackend(config)
        self.client = CapturingClient()
        quiet = type(config)(**{**vars(config), "max_reasks": 0, "max_retries": 0, "cache_mode": "off"})
        self.openai = OpenAIBackend(quiet, client=self.client)
        self.ledger = self.offline.ledger
        self.name = "offline+sizing"

    def _both(self, kind: str, method: str, request: Any) -> Any:
        self.client.kind = kind
        getattr(self.openai, method)(request)
        return getattr(self.offline, method)(request)

    def score_frontiers(self, request: Any) -> Any:
        return self._both("navigation", "score_frontiers", request)

    def check_target(self, request: Any) -> Any:
        return self._both("target_check", "check_target", request)

    def reflect(self, request: Any) -> Any:
        return self._both("reflection", "reflect", request)

    def summarize(self, request: Any) -> Any:
        return self._both("summary", "summarize", request)

    def answer(self, request: Any) -> Any:
        return self._both("answer", "answer", request)

    def judge(self, request: Any) -> Any:
        return self._both("judge", "judge", request)

    def close(self) -> None:
        for backend in (self.openai, self.offline):
            if hasattr(backend, "close"):
                backend.close()


class SizingFactory(DefaultFactory):
    """Every backend the harness asks for (EQA runs make a second one for the judge) records its calls."""

    backends: ClassVar[list[SizingBackend]] = []

    def make_backend(self, config: Any) -> Any:
        backend = SizingBackend(config.reasoning)
        SizingFactory.backends.append(backend)
        return backend


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    logging.getLogger("metanav").setLevel(logging.ERROR)  # the stand-in answers make every call fall back
    # bench/run_all.py passes its own arguments (script names) through: only a benchmark name counts
    benchmark = next((a for a in argv if a in ("goat", "ovon", "eqa")), "goat")
    cfg = load_config("fast", "metanav", [
        f"eval.benchmark={benchmark}", "eval.episodes=1", "eval.progress=false", "eval.pictures=0", "eval.videos=0",
        "agent.max_steps=25", "sim.goat_min_subtasks=3", "sim.goat_max_subtasks=3",
    ])
    with tempfile.TemporaryDirectory() as out:
        run_evaluation(cfg, out, factory=SizingFactory())
    sizes: dict[str, list[tuple[int, int]]] = defaultdict(list)
    # the episode worker's backend and (EQA) its judge come first; the blind row's two, made after the
    # run for OpenEQA's question-only baseline, would mix its answers into the agent's
    for backend in SizingFactory.backends[:2 if benchmark == "eqa" else 1]:
        for kind, calls in backend.client.sizes.items():
            sizes[kind] += calls
    print(f"{benchmark}: request sizes of the OpenAI backend (image_size {cfg.reasoning.image_size}, "
          f"max_frontier_images {cfg.reasoning.max_frontier_images}); 1 embedded episode")
    print("| kind | calls | text chars (mean) | images (mean, max) | est. input tokens (mean) |")
    print("|---|---|---|---|---|")
    for kind, calls in sorted(sizes.items()):
        chars = [c for c, _ in calls]
        images = [i for _, i in calls]
        tokens = statistics.mean(c / CHARS_PER_TOKEN + TOKENS_PER_IMAGE * i for c, i in calls)
        print(f"| {kind} | {len(calls)} | {statistics.mean(chars):.0f} | {statistics.mean(images):.1f}, {max(images)} "
              f"| {tokens:.0f} |")
    print(f"output tokens per call: at most reasoning.max_completion_tokens = {cfg.reasoning.max_completion_tokens}")


if __name__ == "__main__":
    main()
