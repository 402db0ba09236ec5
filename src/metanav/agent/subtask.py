"""What the phases of Algorithm 1 share within one step and one subtask.

``StepState`` is what one step knows once perception has updated the spatial memory (D1); every
phase reads it and none changes it. ``SubtaskLog`` collects what the harness records about the
current subtask (decisions, recorded failures, per-component latency) into an ``AgentReport``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from metanav.agent.base import AgentReport
from metanav.types import Action, FrontierRegion, Instruction, MapObject


@dataclass(frozen=True)
class StepState:
    """One step of Algorithm 1 after the D1 update."""

    t: int  # step within the episode (GOAT subtasks chain, so t keeps counting)
    k: int  # step within the subtask (1 at the subtask's first act)
    instruction: Instruction
    position: np.ndarray  # the agent's position (m, world frame) at this step
    frontiers: list[FrontierRegion]
    objects: list[MapObject]  # M_sem
    unknown_volume_m3: float  # |V_unk^t|
    views: list[np.ndarray]  # this step's RGB views
    goal_detections: list[str]  # what perception saw in an image goal (categories, most likely first)
    goal_match: int | None = None  # image goals: the map object the goal picture matched (≥ threshold)


# (step state, why) -> the STOP / ANSWER action that ends the subtask (the agent's, for every phase)
Finish = Callable[[StepState, str], Action]


class SubtaskLog:
    """Decisions, failures and latencies of the current subtask, stamped with the agent's step."""

    def __init__(self, clock: Callable[[], int]) -> None:
        self._clock = clock
        self.start()

    def start(self) -> None:
        """A new subtask: a fresh report."""
        self.report = AgentReport()
        self.latency_ms: dict[str, list[float]] = {}
        self.failures: list[str] = []

    def add_latency(self, key: str, ms: float) -> None:
        self.latency_ms.setdefault(key, []).append(float(ms))

    def fail(self, message: str) -> None:
        """A problem the agent recovered from (no path, blocked, bad answer), for the record."""
        self.failures.append(f"step {self._clock()}: {message}")

    def decision(self, phase: str, winner: Any, why: str, **extra: Any) -> None:
        entry = {"step": self._clock(), "phase": phase, "winner": winner, "why": why}
        entry.update(extra)
        self.report.decisions.append(entry)
