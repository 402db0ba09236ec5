"""The blind baseline (OpenEQA's "blind LLM"): answers an EQA question from its wording alone.

It takes no step and sees no observation: at its first ``act`` it asks the reasoning backend to
answer the question with an empty map and no views, exactly the request a MetaNav agent sends at
the end of an episode minus everything it saw. What it scores is what a question's wording gives
away (OpenEQA: blind GPT-4 35.5 LLM-Match on A-EQA), the floor every EQA number is read against.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from metanav.agent.base import AgentReport, MapSnapshot
from metanav.reasoning.base import AnswerRequest
from metanav.types import Action, ActionKind, GoalType, Instruction, Observation


class BlindAgent:
    """A :class:`~metanav.agent.base.NavigationAgent` that answers at once and never moves."""

    def __init__(self, config: Any, reasoning: Any) -> None:
        self.config = config
        self.backend = reasoning
        self._instruction: Instruction | None = None
        self._report = AgentReport()

    def reset(self, instruction: Instruction, new_episode: bool) -> None:
        self._instruction = instruction
        self._report = AgentReport()

    def act(self, observations: list[Observation]) -> Action:
        """Answer (EQA) or stop (navigation goals: a blind agent cannot look for them)."""
        instruction = self._instruction
        if instruction is None:
            raise RuntimeError("BlindAgent.act called before reset")
        if instruction.goal_type != GoalType.QUESTION:
            return Action.stop("blind: no navigation")
        result = self.backend.answer(AnswerRequest(instruction=instruction, objects=[], views=[], agent_position=np.zeros(3)))
        self._report.calls["answer"] = self._report.calls.get("answer", 0) + 1
        self._report.latency_ms.setdefault("answer", []).append(float(result.latency_ms))
        self._report.repaired_answers += int(result.status == "repaired")
        self._report.fallback_answers += int(result.status == "fallback")
        self._report.answer = result.text
        return Action(ActionKind.ANSWER, answer=result.text, rationale="blind: answered from the question alone")

    def report(self) -> AgentReport:
        return self._report

    def snapshot(self) -> MapSnapshot:
        return MapSnapshot(frontiers=[], objects=[])
