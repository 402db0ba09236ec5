"""The offline backend embeds all texts of one request in one model call: same scores as
one call per frontier, fewer calls."""

from __future__ import annotations

import hashlib

import numpy as np

from metanav.reasoning.base import FrontierScoringRequest, TargetCheckRequest
from metanav.reasoning.config import ReasoningConfig
from metanav.reasoning.offline.backend import OfflineBackend
from metanav.reasoning.offline.embedder import Embedder
from metanav.types import GoalType, Instruction


class CountingEmbedder(Embedder):
    """A stand-in model: each text's vector is a pure function of the text (so batching cannot change
    it); counts the model calls and the texts sent."""

    def __init__(self) -> None:
        super().__init__()
        self.calls: list[list[str]] = []

    def _encode(self, texts: list[str]) -> np.ndarray:
        self.calls.append(list(texts))
        rows = []
        for t in texts:
            seed = int.from_bytes(hashlib.sha256(t.encode()).digest()[:8], "little")
            v = np.random.default_rng(seed).normal(size=384)
            rows.append(v / np.linalg.norm(v))
        return np.array(rows, dtype=np.float32)


def _text_request(kit) -> FrontierScoringRequest:
    """A goal scored against the mapped objects' texts (colour, description, neighbours)."""
    objects, frontiers = kit.living_scene()
    goal = Instruction(GoalType.QUESTION, "What colour is the blue sofa near the lamp in the living room?")
    return FrontierScoringRequest(goal, frontiers, objects)


def test_one_model_call_per_scoring_request_with_unchanged_scores(kit):
    request = _text_request(kit)
    batched = OfflineBackend(ReasoningConfig(), embedder=CountingEmbedder())
    scores, reasons = batched.frontier_scores(request)
    assert len(batched.embedder.calls) == 1  # goal + every nearby object's text, once

    # the same rule with one model call per frontier (texts recomputed each time) gives the same scores
    per_frontier = OfflineBackend(ReasoningConfig(), embedder=CountingEmbedder())
    per_frontier._object_texts = lambda *args: None  # type: ignore[method-assign]
    again, why = per_frontier.frontier_scores(request)
    assert again == scores and why == reasons
    assert len(per_frontier.embedder.calls) > 1


def test_a_changed_object_is_embedded_again(kit):
    """The embedding cache is keyed by the text itself: an object whose description changed (it grew,
    got a new neighbour) is re-embedded, an unchanged request costs no model call."""
    request = _text_request(kit)
    backend = OfflineBackend(ReasoningConfig(), embedder=CountingEmbedder())
    first = backend.frontier_scores(request)
    backend.frontier_scores(request)
    assert len(backend.embedder.calls) == 1  # everything cached
    request.objects[0].description = "a large blue sofa (2.4×0.9×1.0 m, large)"
    changed = backend.frontier_scores(request)
    assert len(backend.embedder.calls) == 2
    assert any("large blue sofa" in t for t in backend.embedder.calls[1])
    assert changed[0].keys() == first[0].keys()


def test_target_check_embeds_its_candidates_at_once(kit):
    objects = [
        kit.make_object(1, "sofa", 1.0, 1.0, color=(40, 70, 200)),
        kit.make_object(2, "sofa", 5.0, 1.0, color=(200, 30, 30)),
        kit.make_object(3, "sofa", 9.0, 1.0, color=(40, 150, 50)),
        kit.make_object(4, "lamp", 1.5, 1.5),
    ]
    backend = OfflineBackend(ReasoningConfig(), embedder=CountingEmbedder())
    goal = Instruction(GoalType.DESCRIPTION, "the blue sofa near the lamp")
    result = backend.check_target(TargetCheckRequest(goal, objects))
    # the head "sofa" is a mapped category (no model call); one call for the three sofas' texts
    assert len(backend.embedder.calls) == 1
    assert len(backend.embedder.calls[0]) == 4  # the goal and the three sofas
    assert result.status == "parsed"


def test_description_frontier_scoring_is_one_model_call(kit):
    """Description goals are scored from their head, neighbours and room against the nearby objects'
    categories: all of them go to the model at once, and a second request costs nothing."""
    objects, frontiers = kit.living_scene()
    goal = Instruction(GoalType.DESCRIPTION, "the blue couch near the lamp in the living room")
    backend = OfflineBackend(ReasoningConfig(), embedder=CountingEmbedder())
    first = backend.frontier_scores(FrontierScoringRequest(goal, frontiers, objects))
    assert len(backend.embedder.calls) == 1
    assert {"couch", "lamp", "living room"} <= set(backend.embedder.calls[0])
    assert backend.frontier_scores(FrontierScoringRequest(goal, frontiers, objects)) == first
    assert len(backend.embedder.calls) == 1
