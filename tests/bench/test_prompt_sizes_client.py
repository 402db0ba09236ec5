"""bench/bench_prompt_sizes.py's stand-in client must keep the shape the OpenAI backend calls, or the
bench breaks silently (it did once: the backend moved to ``with_raw_response``)."""

from __future__ import annotations

import importlib.util
import logging
from pathlib import Path

from metanav.reasoning.base import SummaryRequest
from metanav.reasoning.config import ReasoningConfig
from metanav.reasoning.openai.backend import OpenAIBackend
from metanav.types import GoalType, Instruction

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_prompt_sizes.py"


def _bench_module():
    spec = importlib.util.spec_from_file_location("bench_prompt_sizes", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_capturing_client_records_a_request_the_backend_accepts_the_answer_of(caplog) -> None:
    client = _bench_module().CapturingClient()
    config = ReasoningConfig(backend="openai", model="gpt-4o", base_url="http://127.0.0.1:9/v1",
                             max_reasks=0, max_retries=0, cache_mode="off")
    backend = OpenAIBackend(config, client=client)
    client.kind = "summary"
    with caplog.at_level(logging.WARNING, logger="metanav"):
        backend.summarize(SummaryRequest(Instruction(GoalType.OBJECT, "find a chair", category="chair"), "", []))
    assert len(client.sizes["summary"]) == 1
    # the stand-in's "{}" was read and parsed as an answer (it lacks a summary), not a failed request
    assert "lacks" in caplog.text and "request failed" not in caplog.text
    chars, images = client.sizes["summary"][0]
    assert chars > 100 and images == 0
