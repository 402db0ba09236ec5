"""The blind baseline: zero steps, an empty map, and a judge that is not the answerer."""

from __future__ import annotations

import numpy as np

from metanav.agent import build_agent
from metanav.agent.blind import BlindAgent
from metanav.config import load_config
from metanav.evaluation.scoring.blind import blind_llm_match
from metanav.reasoning.base import AnswerResult, JudgeResult
from metanav.types import ActionKind, Episode, GoalType, Instruction, Pose, Subtask


class RecordingBackend:
    """Answers "No" to everything and marks 5 for an exact match, 1 otherwise; records every call."""

    def __init__(self) -> None:
        self.answer_requests: list = []
        self.judge_requests: list = []

    def answer(self, request):
        self.answer_requests.append(request)
        return AnswerResult(text="No")

    def judge(self, request):
        self.judge_requests.append(request)
        same = (request.candidate_answer or "").lower() == request.reference_answer.lower()
        return JudgeResult(score=5 if same else 1)

    def _unused(self, request):
        raise AssertionError("the blind agent only answers")

    score_frontiers = check_target = reflect = summarize = _unused


class Perception:
    def detect(self, observation):
        return []


def _question(text: str, answer: str) -> Episode:
    return Episode(f"q-{text}", "embedded/seed-00001", "eqa", Pose.from_yaw(np.zeros(3), 0.0),
                   [Subtask(GoalType.QUESTION, "", [], question=text, answer=answer)])


def test_blind_agent_answers_at_once_from_an_empty_map():
    backend = RecordingBackend()
    agent = build_agent(load_config("fast", "blind"), Perception(), backend)
    assert isinstance(agent, BlindAgent)
    agent.reset(Instruction(GoalType.QUESTION, "Is the lamp in the bedroom turned on?"), new_episode=True)
    action = agent.act([])
    assert action.kind == ActionKind.ANSWER and action.answer == "No"
    (request,) = backend.answer_requests
    assert request.objects == [] and request.views == []
    assert agent.report().calls == {"answer": 1} and agent.snapshot().objects == []


def test_blind_llm_match_uses_a_separate_judge():
    made: list[RecordingBackend] = []

    def make_backend(config):
        made.append(RecordingBackend())
        return made[-1]

    episodes = [_question("Is there a piano in the office?", "no"), _question("Is the tv turned on?", "yes"),
                _question("How many chairs are in the kitchen?", "3"), _question("Is there a bed?", "No")]
    score = blind_llm_match(load_config("fast", "blind"), episodes, make_backend)
    assert score == 50.0  # "No" is right for two of four questions: marks 5, 1, 1, 5
    answerer, judge = made
    assert len(answerer.answer_requests) == 4 and not answerer.judge_requests
    assert len(judge.judge_requests) == 4 and not judge.answer_requests


def test_blind_llm_match_without_questions_is_none():
    nav = Episode("e", "embedded/seed-00001", "goat", Pose.from_yaw(np.zeros(3), 0.0), [Subtask(GoalType.OBJECT, "bed", [])])
    assert blind_llm_match(load_config("fast"), [nav], lambda c: RecordingBackend()) is None
