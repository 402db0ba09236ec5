"""The blind row of every EQA table: the blind agent's LLM-Match on the run's own questions.

OpenEQA prints a blind LLM beside every EQA result (blind GPT-4: 35.5 on A-EQA): what the question's
wording alone earns. :func:`blind_llm_match` answers each question of ``episodes`` with the blind
agent (zero steps, empty map; :mod:`metanav.agent.blind`) through a fresh reasoning backend, and has
each answer marked by a second, separate backend instance that never answered anything (the judge).
It costs one answer and one judge call per question and no environment.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from metanav.evaluation.scoring import metrics
from metanav.types import Episode, GoalType, Instruction


def blind_llm_match(config: Any, episodes: Sequence[Episode], make_backend: Any = None) -> float | None:
    """Mean LLM-Match (0..100) of the blind agent over the question subtasks of ``episodes``
    (None when there is none, or the backend cannot answer or judge). ``make_backend(config)`` builds a reasoning backend (default:
    :func:`metanav.reasoning.build_backend` of ``config.reasoning``); it is called twice, so the
    judge is never the backend that answered."""
    from metanav.agent.blind import BlindAgent
    from metanav.reasoning.base import JudgeRequest

    if make_backend is None:
        from metanav.reasoning import build_backend

        def make_backend(cfg: Any) -> Any:
            return build_backend(cfg.reasoning)

    answerer, judge = make_backend(config), make_backend(config)
    if not callable(getattr(answerer, "answer", None)) or not callable(getattr(judge, "judge", None)):
        return None  # a backend that cannot answer or judge has no blind row
    try:
        agent = BlindAgent(config, answerer)
        marks: list[float] = []
        for episode in episodes:
            for sub in episode.subtasks:
                if sub.goal_type != GoalType.QUESTION or sub.answer is None:
                    continue
                agent.reset(Instruction(GoalType.QUESTION, sub.question), new_episode=True)
                answer = agent.act([]).answer
                if answer is None or not str(answer).strip():
                    mark = 1.0  # OpenEQA: a missing answer scores 1
                else:
                    mark = float(judge.judge(JudgeRequest(sub.question, sub.answer, answer, list(sub.extra_answers))).score)
                marks.append(metrics.llm_match_score(mark))
    finally:
        for backend in (answerer, judge):
            closer = getattr(backend, "close", None)
            if callable(closer):
                closer()
    return float(np.mean(marks)) if marks else None
