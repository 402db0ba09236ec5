"""One GOAT episode end to end (``metanav eval``) against an endpoint that fails in every way there is.

The fault server cycles through invalid UTF-8 and lone-surrogate escapes, cut-off bodies, HTTP 200
error objects, unasked event streams, 2 MB answers, 5xx, dropped connections, garbage, half JSON and
a too-slow answer, with poisoned but usable answers between. The run must finish (bounded by the
request count, not by a timer), record its fallbacks, send the views, and every request after a
poisoned answer must still encode. Its wall time is measured by ``bench/bench_faults.py``.
"""

from __future__ import annotations

import json

import pytest

from metanav.cli import main

pytestmark = pytest.mark.timeout(240)

SMALL = [
    "sensor.width=64", "sensor.height=64", "sensor.initial_views=3", "agent.max_steps=5",
    "sim.goat_min_subtasks=2", "sim.goat_max_subtasks=2", "sim.min_rooms=4", "sim.max_rooms=5",
    "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20",
]


def fault_run_args(base_url: str, out: str) -> list[str]:
    return [
        "eval", "--benchmark", "goat", "--episodes", "1", "--out", out, "--no-progress",
        "--reasoning", "openai", "--model", "test-vlm", *SMALL,
        f"reasoning.base_url={base_url}", "reasoning.api_key_env=METANAV_TEST_KEY",
        "reasoning.timeout_s=0.3", "reasoning.backoff_base_s=0.01", "reasoning.backoff_max_s=0.02",
        "reasoning.breaker_cooldown_s=0.5",
    ]


def _run(fake_server, tmp_path, monkeypatch, capsys, cycle, answer):
    monkeypatch.setenv("METANAV_TEST_KEY", "k")
    fake_server.models = ["test-vlm"]
    fake_server.cycle = cycle
    fake_server.responder = answer
    out = tmp_path / "run"
    rc = main(fault_run_args(fake_server.base_url, str(out)))
    printed = capsys.readouterr().out
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text(encoding="utf-8").splitlines()]
    return rc, printed, records, (out / "report.md").read_text(encoding="utf-8")


def test_goat_episode_against_the_fault_server_finishes_with_fallbacks_recorded(
    fake_server, hostile, tmp_path, monkeypatch, capsys
):
    rc, printed, records, report = _run(fake_server, tmp_path, monkeypatch, capsys, hostile.cycle, hostile.answer)
    assert rc == 0 and [r["subtask_index"] for r in records] == [0, 1]
    calls = sum(sum(r["calls"].values()) for r in records)
    fallbacks = sum(r["fallback_answers"] for r in records)
    steps = sum(r["steps"] for r in records)
    assert calls > 0 and fallbacks > 0 and steps > 0
    assert any("fell back" in f for r in records for f in r["failures"])
    # bounded: at most (1 + retries) · (1 + re-asks) requests per logical call (defaults 4 · 3)
    assert 0 < fake_server.count <= 12 * calls
    images = [p for body in fake_server.requests for m in body["messages"] if isinstance(m["content"], list)
              for p in m["content"] if p.get("type") == "image_url"]
    assert images, "no views were sent"
    # nothing poisoned reached a record or a later prompt: every record is clean UTF-8 JSON
    for r in records:
        json.dumps(r, ensure_ascii=False).encode("utf-8")
    for body in fake_server.requests:  # as the server decoded them: no lone surrogate, not even as an escape
        sent = json.dumps(body, ensure_ascii=False)
        assert "\\ud800" not in sent and not any(0xD800 <= ord(ch) <= 0xDFFF for ch in sent)
    if fallbacks > 0.05 * calls:
        assert report.startswith("# ") and "WARNING:" in report.split("## Headline")[0]
        assert "WARNING:" in printed


def test_a_dead_endpoint_with_offline_fallback_records_the_open_circuit(dead_url, tmp_path, monkeypatch, capsys):
    """Preflight refuses a dead endpoint; allowed to go on, every call falls back fast and the
    episode's records say that the circuit opened (not only how many calls fell back)."""
    monkeypatch.setenv("METANAV_TEST_KEY", "k")
    out = tmp_path / "run"
    assert main(fault_run_args(dead_url, str(out))) != 0
    assert not (out / "episodes.jsonl").exists()
    capsys.readouterr()
    assert main([*fault_run_args(dead_url, str(out)), "--allow-offline-fallback"]) == 0
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text(encoding="utf-8").splitlines()]
    failures = [f for r in records for f in r["failures"]]
    assert any(f.startswith("endpoint: circuit opened") for f in failures), failures
    assert sum(r["fallback_answers"] for r in records) > 0
