"""The offline judge marks from the three strings it gets; a wrong room is wrong."""

from __future__ import annotations

import pytest

from metanav.reasoning.base import JudgeRequest
from metanav.reasoning.offline.embedder import Embedder
from metanav.reasoning.offline.judge import OfflineJudge


@pytest.fixture(scope="module")
def judge() -> OfflineJudge:
    return OfflineJudge(Embedder.shared())


@pytest.mark.parametrize(
    "reference, candidate, mark",
    [
        ("In the kitchen", "In the kitchen", 5),
        ("In the kitchen", "kitchen", 5),
        ("In the kitchen", "In the dining room", 1),
        ("In the living room", "next to the sofa in the living room", 5),
        ("In the bedroom", "In the bathroom", 1),
    ],
)
def test_room_answers_agree_or_not(judge, reference, candidate, mark):
    assert judge.judge_score(JudgeRequest("Where is the blue sofa?", reference, candidate))[0] == mark
