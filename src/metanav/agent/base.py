"""The agent interface the evaluation harness drives (Habitat style: ``reset`` then ``act``).

``AgentReport`` is everything the harness records about one subtask besides the environment's own
measurements: model calls by kind (paper Table 7), latency per component (Table 6), the decisions
and reflections (for the pictures of Figures 1 and 7) and how many model answers were repaired or
fell back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from metanav.types import Action, FrontierRegion, Instruction, MapObject, Observation, Reflection


@dataclass
class AgentReport:
    calls: dict[str, int] = field(default_factory=dict)  # kind -> count (navigation, reflection, ...)
    latency_ms: dict[str, list[float]] = field(default_factory=dict)  # component -> per-call times
    decisions: list[dict[str, Any]] = field(default_factory=list)  # step, phase, winner, scores, why
    reflections: list[Reflection] = field(default_factory=list)
    trajectory: list[np.ndarray] = field(default_factory=list)  # agent positions, one per step
    repaired_answers: int = 0
    fallback_answers: int = 0
    answer: str | None = None  # EQA
    failures: list[str] = field(default_factory=list)  # recorded problems (backend down, no path…)
    # Image goals with matching on: the best match of the goal picture so far — score, the map object
    # it named (object_id, centroid, category), inliers, source ("crop" / "frame"), accepted (≥ the
    # threshold), or problem (a refused goal picture). None for other goals / matching off.
    image_goal: dict[str, Any] | None = None


@dataclass
class MapSnapshot:
    """What the agent's map holds, for pictures: frontiers, objects, the 2D explored/obstacle map."""

    frontiers: list[FrontierRegion]
    objects: list[MapObject]
    occupancy: np.ndarray | None = None  # (H, W) int8: -1 unknown, 0 free, 1 occupied
    origin_xz: tuple[float, float] = (0.0, 0.0)  # world (x, z) of cell (0, 0)
    resolution_m: float = 0.1


@runtime_checkable
class NavigationAgent(Protocol):
    def reset(self, instruction: Instruction, new_episode: bool) -> None:
        """Start a subtask. ``new_episode=False`` keeps map and memory (GOAT subtasks chain)."""

    def act(self, observations: list[Observation]) -> Action:
        """Decide one step from this step's views."""

    def report(self) -> AgentReport:
        """What happened in the current subtask so far."""

    def snapshot(self) -> MapSnapshot:
        """The current map, for pictures."""
