"""A hostile endpoint cannot poison or stall the OpenAI backend.

Against the local fault server (127.0.0.1, tests/reasoning/conftest.py): invalid Unicode, cut-off
bodies, HTTP 200 error objects, unasked event streams, 2 MB answers, dead ports. Speed claims are
made by counting requests the server received, never by timing.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from metanav.evaluation.scoring.summary import fallback_warning
from metanav.reasoning.base import FrontierScoringRequest, ReasoningError, ReflectionRequest, SummaryRequest
from metanav.reasoning.config import ReasoningConfig
from metanav.reasoning.openai import backend as ob
from metanav.reasoning.openai.backend import OpenAIBackend
from metanav.reasoning.openai.health import run_preflight
from metanav.reasoning.openai.sanitize import REPLACEMENT, clean_text, clean_value, sendable
from metanav.reasoning.parsing import parse_reflection
from metanav.types import EpisodicEntry, GoalType, Instruction, Reflection

pytestmark = pytest.mark.timeout(60)

# the worst reflection text the parser accepts: a lone surrogate (as a JSON escape), NUL and ESC
# escapes, raw control bytes, and a list far longer than any prompt should carry
WORST_REFLECTION = (
    '{"avoid": ["the hall \\ud800 by the door\\u0000", "x\\u001b[31m"], '
    '"try": [' + ", ".join(f'"frontier {i}"' for i in range(500)) + '], '
    '"evidence": "stuck \\udfff\\u0000 for ages ' + "e" * 9000 + '", "try_frontier_ids": [2]}'
)


class Clock:
    """A hand-driven monotonic clock (s)."""

    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def config(base_url: str, **over) -> ReasoningConfig:
    settings = {"backend": "openai", "model": "test-vlm", "llm_model": "test-llm", "base_url": base_url,
                "api_key_env": "METANAV_TEST_KEY", "timeout_s": 0.3, "max_retries": 3, "backoff_base_s": 0.01,
                "backoff_max_s": 0.02, "max_reasks": 1}
    settings.update(over)
    return ReasoningConfig(**settings)


def backend(base_url: str, clock=None, **over) -> OpenAIBackend:
    kwargs = {"sleep": lambda s: None}
    if clock is not None:
        kwargs["clock"] = clock
    return OpenAIBackend(config(base_url, **over), **kwargs)


def scores_json(ids, best):
    return json.dumps({"scores": [{"id": i, "score": 0.9 if i == best else 0.2, "reason": "r"} for i in ids]})


def scoring(kit, reflection=None, episode="ep-1"):
    objects, frontiers = kit.living_scene()
    goal = Instruction(GoalType.OBJECT, "couch", category="couch", episode_id=episode)
    return FrontierScoringRequest(goal, frontiers, objects, agent_position=np.zeros(3), reflection=reflection)


def reflection_request(kit):
    _, frontiers = kit.living_scene()
    entries = [EpisodicEntry(i, np.array([i, 0.0, 0.0]), "move", f"frontier {i}", i, 0.0) for i in range(3)]
    return ReflectionRequest(kit.object_goal("couch"), "", entries, frontiers=frontiers)


def sent_text(body) -> str:
    return json.dumps(body, ensure_ascii=False)


# ------------------------------------------------------------------------- 1. the model-text boundary


def test_cleaning_replaces_surrogates_drops_controls_and_caps():
    text, repairs = clean_text("a\ud800b\x00c\x1bd\te\nf" + "z" * 50, max_chars=20)
    assert text == f"a{REPLACEMENT}bcd\te\nf" + "z" * 11 and len(repairs.notes()) == 3  # 2 dropped, then cut to 20
    value, repairs = clean_value({"k\udfff": ["\x00x"] * 10, "n": 3}, max_chars=10, max_items=4)
    assert value == {f"k{REPLACEMENT}": ["x"] * 4, "n": 3} and repairs
    escaped, repairs = clean_text('{"e": "a \\ud800 b \\ud83d\\ude00 c \\\\ud800"}', 1000)
    assert escaped == '{"e": "a \\ufffd b \\ud83d\\ude00 c \\\\ud800"}'  # lone escape fixed; pair, literal kept
    assert json.loads(escaped)["e"] == "a \ufffd b \U0001f600 c \\ud800" and repairs
    scores = {i: 0.5 for i in range(10)}  # one score per frontier: mappings are never cut
    assert clean_value(scores, 10, 4)[0] == scores
    assert clean_value({"a": [1.0, "ok"]}, 10, 4)[1].notes() == []  # clean input: nothing recorded
    json.dumps(sendable({"content": [{"text": "\ud800\x00"}]}), ensure_ascii=False).encode("utf-8")


def test_poisoned_reflection_is_cleaned_and_later_prompts_still_go_out(fake_server, kit):
    req = scoring(kit)
    fake_server.push(("ok", WORST_REFLECTION))
    fake_server.responder = lambda body: scores_json(req.frontier_ids, best=3)
    be = backend(fake_server.base_url, max_list_items=4, max_field_chars=500)
    refl = be.reflect(reflection_request(kit))
    r = refl.reflection
    assert refl.status == "repaired" and "lone surrogate" in refl.error and "cut" in refl.error
    for text in [*r.avoid, *r.try_next, r.evidence, refl.raw_text]:
        assert not any(0xD800 <= ord(ch) <= 0xDFFF for ch in text) and "\x00" not in text and "\x1b" not in text
    assert len(r.try_next) == 4 and len(r.evidence) == 500
    # the cleaned reflection rides in the next scoring prompt: it encodes, is sent once, is answered
    req.reflection = r
    res = be.score_frontiers(req)
    assert res.status == "parsed", res.error
    assert res.best() == 3 and fake_server.count == 2 and res.api_requests == 1


def test_a_prompt_built_from_the_worst_text_the_parser_accepts_is_sent(fake_server, kit):
    parsed = parse_reflection(WORST_REFLECTION, [1, 2, 3, 4, 5])  # the parser alone keeps the surrogates
    assert parsed.ok and "\ud800" in parsed.value.avoid[0]
    v = parsed.value
    worst = Reflection(v.avoid, v.try_next, v.evidence + "\ud83d", v.avoid_regions, v.try_frontier_ids)
    req = scoring(kit, reflection=worst)
    fake_server.responder = lambda body: scores_json(req.frontier_ids, best=2)
    res = backend(fake_server.base_url).score_frontiers(req)
    assert res.status == "parsed" and fake_server.count == 1
    assert REPLACEMENT in sent_text(fake_server.requests[0])


def test_invalid_utf8_bytes_in_the_body_are_replaced(fake_server, kit):
    req = scoring(kit)
    good = scores_json(req.frontier_ids, best=4).replace('"r"', '"caf\\u00e9 \\ud800"')
    body = json.dumps(kit.completion(good)).encode().replace(b"caf", b"\xff\xfe")
    fake_server.push(("raw", body))
    res = backend(fake_server.base_url).score_frontiers(req)
    assert res.status == "repaired" and res.best() == 4 and fake_server.count == 1
    assert "invalid UTF-8" in res.error and "lone surrogate" in res.error
    assert all(0xD800 > ord(ch) or ord(ch) > 0xDFFF for ch in "".join(res.reasons.values()))


# --------------------------------------------------------------------- 2. retry only what the server did


@pytest.mark.parametrize(
    "fault, outcome, requests",
    [
        (("error200", 503, "model overloaded"), "parsed", 2),  # server trouble: retried
        (("error200", 404, "The model `test-vlm` does not exist"), "fallback", 1),  # refused: not retried
        (("cut", "{}"), "parsed", 2),  # connection closed mid-body: retried
        (("half_json", "{}"), "parsed", 2),  # a complete HTTP body holding half a JSON: retried
    ],
    ids=["200-error-5xx", "200-error-4xx", "cut-body", "half-json"],
)
def test_server_faults_are_classified(fake_server, kit, fault, outcome, requests):
    req = scoring(kit)
    fake_server.push(fault)
    fake_server.responder = lambda body: scores_json(req.frontier_ids, best=5)
    res = backend(fake_server.base_url).score_frontiers(req)
    assert res.status == outcome and fake_server.count == requests == res.api_requests
    if fault[0] == "error200":
        assert "error object" in res.error
    if fault[0] in ("cut", "half_json"):
        assert "cut off" in res.error  # the first request's fault is named in the record


def test_unasked_event_stream_is_joined_into_one_answer(fake_server, kit):
    req = scoring(kit)
    fake_server.push(("stream", scores_json(req.frontier_ids, best=2)))
    res = backend(fake_server.base_url).score_frontiers(req)
    assert res.status == "repaired" and res.best() == 2 and fake_server.count == 1
    assert "event stream" in res.error
    assert "stream" not in fake_server.requests[0] or fake_server.requests[0]["stream"] is False


def test_two_megabyte_answer_is_capped_before_parsing(fake_server, kit):
    req = scoring(kit)
    fake_server.push(("huge", scores_json(req.frontier_ids, best=1) + "\n", 2_000_000))
    be = backend(fake_server.base_url)
    res = be.score_frontiers(req)
    assert res.status == "repaired" and res.best() == 1 and fake_server.count == 1
    assert len(res.raw_text) == be.config.max_answer_chars and "cut" in res.error
    fake_server.push(("huge", "", 2_000_000), ("huge", "", 2_000_000))  # pure filler: re-ask, then fallback
    junk = be.score_frontiers(req)
    assert junk.status == "fallback" and fake_server.count == 3 and junk.attempts == 2


def test_our_side_encoding_error_is_not_retried(fake_server, kit, monkeypatch):
    monkeypatch.setattr(ob, "sendable", lambda messages: messages)  # as if the boundary had a hole
    req = scoring(kit, reflection=Reflection(["\ud800"], [], ""))
    res = backend(fake_server.base_url).score_frontiers(req)
    assert res.status == "fallback" and fake_server.count == 0 and res.api_requests == 0
    assert "our side" in res.error and "UnicodeEncodeError" in res.error


def test_our_side_bug_after_an_answer_fails_the_call_at_once(fake_server, kit, monkeypatch):
    def broken(text, ids):
        raise TypeError("a bug in our parser")

    monkeypatch.setattr(ob, "parse_frontier_scores", broken)
    req = scoring(kit)
    fake_server.responder = lambda body: scores_json(req.frontier_ids, best=1)
    res = backend(fake_server.base_url).score_frontiers(req)
    assert res.status == "fallback" and fake_server.count == 1 and "our-side error" in res.error
    assert set(res.scores.values()) == {0.5}


# ------------------------------------------------------------------------- 3. breaker and time budget


def test_breaker_opens_after_consecutive_failures_and_fails_fast(fake_server, kit):
    req = scoring(kit)
    fake_server.cycle = [("status", 500)]
    clock = Clock()
    be = backend(fake_server.base_url, clock=clock, breaker_failures=3, breaker_cooldown_s=30.0)
    results = [be.score_frontiers(req) for _ in range(10)]
    assert all(r.status == "fallback" for r in results)
    assert fake_server.count == 3  # 3 failed requests opened the circuit; 9 calls sent nothing
    assert "circuit open" in results[5].error and results[5].api_requests == 0
    snap = be.ledger.snapshot()
    assert len(snap.events) == 1 and "circuit opened after 3" in snap.events[0]
    clock.t += 31.0  # cool-down over: one trial request; it fails, so the circuit opens again
    be.score_frontiers(req)
    assert fake_server.count == 4 and be.breaker.opened == 2
    clock.t += 31.0
    fake_server.cycle = []
    fake_server.responder = lambda body: scores_json(req.frontier_ids, best=2)
    assert be.score_frontiers(req).status == "parsed" and "closed" in be.ledger.snapshot().events[-1]


def test_ten_calls_against_a_dead_port_make_three_attempts(dead_url, kit):
    be = backend(dead_url, breaker_failures=3)
    results = [be.score_frontiers(scoring(kit)) for _ in range(10)]
    assert all(r.status == "fallback" for r in results)
    assert be.requests_sent == 3 and "connection refused" in results[0].error


def test_call_budget_stops_retries(fake_server, kit):
    req = scoring(kit)
    clock = Clock()

    def slow(body):
        clock.t += 4.0  # every request costs 4 s of (hand-driven) wall time
        return "not json"

    fake_server.responder = slow
    be = backend(fake_server.base_url, clock=clock, call_budget_s=10.0, max_reasks=5, breaker_failures=0)
    res = be.score_frontiers(req)
    assert res.status == "fallback" and "time budget" in res.error
    assert fake_server.count == 3  # asked at 0, 4 and 8 s; no re-ask after the 10 s deadline


def test_episode_budget_falls_back_without_requests_then_resets(fake_server, kit):
    clock = Clock()

    def answer(body):
        clock.t += 10.0
        return json.dumps({"summary": "ok"})

    fake_server.responder = answer
    be = backend(fake_server.base_url, clock=clock, episode_budget_s=25.0)
    ins = Instruction(GoalType.OBJECT, "bed", category="bed", episode_id="ep-7")
    statuses = [be.summarize(SummaryRequest(ins, "", [])).status for _ in range(5)]
    assert statuses == ["parsed"] * 3 + ["fallback"] * 2 and fake_server.count == 3
    assert be.time_budget.spent_s("ep-7") == pytest.approx(30.0)
    other = Instruction(GoalType.OBJECT, "bed", category="bed", episode_id="ep-8")
    assert be.summarize(SummaryRequest(other, "", [])).status == "parsed" and fake_server.count == 4


# --------------------------------------------------------------------------- preflight and warning


def test_preflight_passes_for_a_listed_model(fake_server):
    fake_server.models = ["test-vlm", "test-llm"]
    backend(fake_server.base_url).preflight()
    assert fake_server.count == 0  # the listing sufficed: no completion was requested


def test_preflight_confirms_an_unlisted_name_with_one_tiny_request(fake_server):
    fake_server.listing = ["/models/llama-3.gguf"]  # llama.cpp lists its file, serves any name
    fake_server.responder = lambda body: "OK"
    backend(fake_server.base_url).preflight()
    assert fake_server.count == 2 and fake_server.requests[0]["max_tokens"] == 1


def test_preflight_names_an_unknown_model(fake_server):
    fake_server.models = ["llava"]
    with pytest.raises(ReasoningError, match="'test-vlm' is unknown at http://127.0.0.1"):
        backend(fake_server.base_url).preflight()


def test_preflight_names_a_dead_endpoint_unless_fallback_is_allowed(dead_url):
    be = backend(dead_url)
    with pytest.raises(ReasoningError, match="cannot be reached.*--allow-offline-fallback"):
        run_preflight(be, allow_offline_fallback=False)
    warning = run_preflight(be, allow_offline_fallback=True)
    assert warning is not None and "cannot be reached" in warning


def test_harness_preflight_fails_before_any_episode(dead_url, monkeypatch):
    from metanav.config import load_config
    from metanav.evaluation.run.harness import ConfigError, DefaultFactory

    monkeypatch.setenv("METANAV_TEST_KEY", "k")
    cfg = load_config(overrides=["reasoning.backend=openai", f"reasoning.base_url={dead_url}",
                                 "reasoning.api_key_env=METANAV_TEST_KEY"])
    with pytest.raises(ConfigError, match="cannot be reached"):
        DefaultFactory().preflight(cfg)
    cfg.reasoning.allow_offline_fallback = True
    DefaultFactory().preflight(cfg)  # goes on, with a warning


def test_fallback_warning_threshold():
    assert fallback_warning(100, 5, 0.05) is None
    assert fallback_warning(100, 6, 0.05).startswith("WARNING: 6 of 100 model calls (6%)")
    assert fallback_warning(0, 0, 0.05) is None


# ------------------------------------------------------------------------------------------- cache


def test_cache_key_includes_the_endpoint(fake_server, dead_url, kit, tmp_path):
    req = scoring(kit)
    fake_server.responder = lambda body: scores_json(req.frontier_ids, best=4)
    cache = {"cache_mode": "read-write", "cache_path": str(tmp_path / "c.sqlite")}
    live = backend(fake_server.base_url, **cache)
    assert live.score_frontiers(req).best() == 4
    live.close()
    other = backend(dead_url, **cache)  # same model name, another server: must not get live's answer
    res = other.score_frontiers(req)
    assert res.status == "fallback" and not res.cached
    again = backend(fake_server.base_url + "/", **cache)  # the same endpoint, spelled with a slash
    assert again.score_frontiers(req).cached and fake_server.count == 1


def test_allow_offline_fallback_flag_sets_the_key():
    from metanav.cli import build_parser
    from metanav.commands.options import flag_overrides

    args = build_parser().parse_args(["eval", "--allow-offline-fallback"])
    assert "reasoning.allow_offline_fallback=true" in flag_overrides(args)
    assert "reasoning.allow_offline_fallback=true" not in flag_overrides(build_parser().parse_args(["eval"]))
