"""The interface: requests validate, the ledger counts, the registry builds, prompts and images load."""

from __future__ import annotations

import numpy as np
import pytest

from metanav.config import ConfigError, load_config
from metanav.reasoning import available_backends, build_backend
from metanav.reasoning.base import (
    CALL_KINDS,
    CallInfo,
    CallLedger,
    FrontierScores,
    FrontierScoringRequest,
    JudgeResult,
    TargetCheckRequest,
    goal_text,
    objects_near_frontier,
)
from metanav.reasoning.cache import ResponseCache, request_key
from metanav.reasoning.config import ReasoningConfig
from metanav.reasoning.openai.images import decode_data_url, encode_image
from metanav.reasoning.templates import PROMPT_FILES, load_template, render
from metanav.types import GoalType, Instruction


def test_requests_validate_their_inputs(kit):
    objects, frontiers = kit.living_scene()
    goal = kit.object_goal("bed")
    with pytest.raises(TypeError, match="Instruction"):
        FrontierScoringRequest("bed", frontiers, objects)
    with pytest.raises(ValueError, match="agent_position"):
        FrontierScoringRequest(goal, frontiers, objects, agent_position=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="unique"):
        FrontierScoringRequest(goal, [frontiers[0], frontiers[0]], objects)
    with pytest.raises(ValueError, match="agent_position"):
        TargetCheckRequest(goal, objects, agent_position=[1.0, 2.0])


def test_ledger_counts_by_kind_and_outcome():
    ledger = CallLedger()
    ledger.record("navigation", FrontierScores(scores={}, latency_ms=5.0, prompt_tokens=10, completion_tokens=3, api_requests=2))
    ledger.record("navigation", FrontierScores(scores={}, status="repaired", latency_ms=7.0, cached=True))
    ledger.record("judge", JudgeResult(score=9, status="fallback"))
    snap = ledger.snapshot()
    assert snap.calls == {"navigation": 2, "judge": 1} and snap.latency_ms["navigation"] == [5.0, 7.0]
    assert snap.repaired == {"navigation": 1} and snap.fallback == {"judge": 1}
    assert (snap.prompt_tokens, snap.completion_tokens, snap.api_requests, snap.cache_hits) == (10, 3, 2, 1)
    assert snap.total_calls == 3 and snap.total_repaired == 1 and snap.total_fallback == 1
    ledger.record("navigation", CallInfo())
    assert snap.calls["navigation"] == 2  # a snapshot is a copy
    ledger.reset()
    assert ledger.snapshot().total_calls == 0
    with pytest.raises(ValueError, match="unknown call kind"):
        ledger.record("vision", CallInfo())
    assert set(snap.to_dict()) >= {"calls", "latency_ms", "repaired", "fallback"}
    assert len(CALL_KINDS) == 6


def test_judge_result_clips_and_converts():
    assert JudgeResult(score=9).score == 5 and JudgeResult(score=-1).score == 1
    assert JudgeResult(score=3).llm_match == 50.0


def test_scores_best_breaks_ties_by_id():
    assert FrontierScores(scores={4: 0.5, 2: 0.5, 9: 0.1}).best() == 2
    assert FrontierScores(scores={}).best() is None


def test_registry_and_config():
    assert available_backends() == ["offline", "openai"]
    with pytest.raises(ValueError, match="unknown reasoning backend 'gpt'"):
        build_backend(ReasoningConfig(backend="gpt"))
    with pytest.raises(TypeError):
        build_backend({"backend": "offline"})
    cfg = load_config("fast", overrides=["reasoning.backend=openai", "reasoning.max_calls=5"])
    assert cfg.reasoning.backend == "openai" and cfg.reasoning.max_calls == 5
    with pytest.raises(ConfigError):
        load_config("fast", overrides=["reasoning.api_key=sk-123"])  # no such field: keys never live in config


def test_goal_text_for_every_goal_type():
    assert goal_text(Instruction(GoalType.OBJECT, "couch", category="couch")) == "couch"
    assert goal_text(Instruction(GoalType.DESCRIPTION, "the red chair")) == "the red chair"
    assert goal_text(Instruction(GoalType.IMAGE, ""), ["plant", "shelf", "plant"]) == "an image showing plant, shelf"
    assert goal_text(Instruction(GoalType.QUESTION, "How many beds?")) == "How many beds?"


def test_objects_near_frontier_uses_the_extent(kit):
    f = kit.make_frontier(1, 0.0, 0.0)
    objs = [kit.make_object(1, "a", 0.5, 0.0), kit.make_object(2, "b", 3.4, 0.0), kit.make_object(3, "c", 0.0, 2.0)]
    assert [o.object_id for o in objects_near_frontier(f, objs, 1.6)] == [1, 3]


def test_every_prompt_file_ships_and_renders():
    for name in PROMPT_FILES:
        assert load_template(name).template.strip()
    with pytest.raises(ValueError, match="needs a value"):
        render("reask.txt")
    with pytest.raises(ValueError, match="unknown prompt"):
        load_template("nope.txt")


def test_images_are_resized_and_round_trip():
    img = np.zeros((30, 50, 3), np.uint8)
    img[:, :25] = (255, 0, 0)
    back = decode_data_url(encode_image(img, 40, "png"))
    assert back.shape == (40, 40, 3) and tuple(back[20, 5]) == (255, 0, 0) and tuple(back[20, 35]) == (0, 0, 0)
    assert decode_data_url(encode_image(np.ones((8, 8)), 16, "jpeg")).shape == (16, 16, 3)
    assert encode_image(img, 40) == encode_image(img.copy(), 40)  # deterministic → cache hits
    with pytest.raises(ValueError, match="RGB"):
        encode_image(np.zeros((4, 4, 5), np.uint8), 8)
    with pytest.raises(ValueError, match="format"):
        encode_image(img, 8, "gif")


def test_cache_round_trip_and_key(tmp_path):
    a = request_key({"model": "m", "messages": [{"role": "user", "content": "x"}]})
    assert a == request_key({"messages": [{"content": "x", "role": "user"}], "model": "m"})
    assert a != request_key({"model": "m2", "messages": [{"role": "user", "content": "x"}]})
    cache = ResponseCache(tmp_path / "c.sqlite", "read-write")
    assert cache.get(a) is None
    cache.put(a, "navigation", "m", {"text": "hi"})
    assert cache.get(a) == {"text": "hi"} and len(cache) == 1
    cache.close()
    assert ResponseCache(tmp_path / "c.sqlite", "replay").get(a) == {"text": "hi"}
    assert ResponseCache(tmp_path / "c.sqlite", "record").get(a) is None  # record never reads
    with pytest.raises(ValueError, match="cache mode"):
        ResponseCache(tmp_path / "c.sqlite", "sometimes")
