"""Algorithm 1, Phase 1: known-target navigation and the approach to a localized target.

When M_sem changed since the last check (and a planning cycle has passed), the backend is asked
whether the goal is one of the mapped objects (ledger kind "target_check"). A localized target is
approached along a path on the agent's own map — to a navigable point that sees it, or optimistically
through unexplored floor when it was seen from afar — and the subtask ends (STOP / ANSWER) within
``agent.stop_radius_m`` of it in view, or at the best approach point. A target the agent cannot get
closer to is given up after ``agent.approach_patience_steps``; exploration (Phase 3) resumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from metanav.agent.cycles import PlanningCycles
from metanav.agent.geometry import (
    distance_to_box,
    floor_distance,
    line_of_sight,
    next_waypoint,
    path_reaches,
    step_polyline,
    unexplored,
)
from metanav.agent.subtask import Finish, StepState, SubtaskLog
from metanav.reasoning.base import ReasoningBackend, TargetCheckRequest
from metanav.types import Action, MapObject


@dataclass
class GoalState:
    """The localized target of Phase 1 (an object of M_sem) and the progress toward it."""

    object_id: int
    since_step: int
    reason: str
    best_distance: float = math.inf  # closest 2D distance (m) to its box so far
    stalled_steps: int = 0  # steps without getting 0.1 m closer


class KnownTargetNavigator:
    """Phase 1: the target check against M_sem and the approach to the localized object."""

    def __init__(
        self,
        config: Any,
        backend: ReasoningBackend,
        spatial_memory: Any,
        cycles: PlanningCycles,
        log: SubtaskLog,
        finish: Finish,
    ) -> None:
        self.config = config
        self._backend = backend
        self._map = spatial_memory
        self._cycles = cycles
        self._log = log
        self._finish = finish
        self.reset_subtask()

    def reset_subtask(self) -> None:
        """A new goal: nothing localized, nothing given up, the first step checks."""
        self.goal: GoalState | None = None
        self._given_up: set[int] = set()
        self.forget()

    def forget(self) -> None:
        """Drop the localized target and check again at once (object ids changed: map rebuilt, merged)."""
        self.goal = None
        self._checked_signature: frozenset[tuple[int, str]] | None = None
        self._last_check_step: int | None = None

    def mark_blocked(self) -> bool:
        """The approach was blocked repeatedly: run out its patience. False when no target is held."""
        if self.goal is None:
            return False
        self.goal.stalled_steps = int(self.config.agent.approach_patience_steps) + 1
        return True

    def step(self, now: StepState) -> Action | None:
        """Check for the target when due; approach a localized one. None: nothing known, explore."""
        candidates = [o for o in now.objects if int(o.object_id) not in self._given_up]
        if self.goal is None and now.goal_match is not None and now.goal_match in {int(o.object_id) for o in candidates}:
            # the goal picture matched a mapped object: localized, exactly as a text match would be
            self.goal = GoalState(int(now.goal_match), now.t, f"the goal picture matches object {now.goal_match}")
            self._log.decision("target", int(now.goal_match), f"target localized by matching the goal picture (object {now.goal_match})")
        if self.goal is None and candidates:
            signature = frozenset((int(o.object_id), str(o.category)) for o in candidates)
            interval = int(self.config.agent.target_check_interval) or int(self.config.planner.replan_interval)
            due = self._last_check_step is None or now.t - self._last_check_step >= interval
            if signature != self._checked_signature and due:  # M_sem changed: ask again
                self._checked_signature = signature
                self._last_check_step = now.t
                self._check_target(now, candidates)
        if self.goal is None:
            return None
        return self._approach(now)

    def _check_target(self, now: StepState, candidates: list[MapObject]) -> None:
        result = self._backend.check_target(
            TargetCheckRequest(
                instruction=now.instruction,
                objects=candidates,
                agent_position=now.position,
                recent_views=list(now.views),
                goal_detections=list(now.goal_detections),
                step=now.t,
            )
        )
        ids = {int(o.object_id) for o in candidates}
        if result.found and result.object_id is not None and int(result.object_id) in ids:
            self.goal = GoalState(int(result.object_id), now.t, result.reason)
            self._log.decision(
                "target", int(result.object_id),
                f"target localized in M_sem (confidence {result.confidence:.2f}): {result.reason}",
            )
        elif result.found:
            self._log.fail(f"target check named object {result.object_id}, which is not in the map")

    def _approach(self, now: StepState) -> Action | None:
        goal = self.goal
        assert goal is not None
        position = now.position
        obj = next((o for o in now.objects if int(o.object_id) == goal.object_id), None)
        if obj is None:
            self._log.fail(f"localized object {goal.object_id} left the map (merged, pruned or rebuilt); re-checking")
            self.forget()  # ask again at once: the target may be there under a new id
            return self.step(now)
        distance = distance_to_box(position, obj)
        navmap = self._map.navmap
        stop_radius = float(self.config.agent.stop_radius_m)
        if distance <= stop_radius and line_of_sight(navmap, position, obj):
            return self._finish(now, f"within {distance:.2f} m of {obj.category} {obj.object_id}, in view")
        if distance < goal.best_distance - 0.1:
            goal.best_distance, goal.stalled_steps = distance, 0
        else:
            goal.stalled_steps += 1
        approach, path = self._approach_path(position, obj)
        if path is None or approach is None:
            return self._give_up(now, obj, distance, "no path to it on the agent's map")
        at_approach = floor_distance(position, approach) <= 0.25
        if at_approach and (distance <= 1.5 * stop_radius or goal.stalled_steps > 1):
            return self._finish(now, f"at the best approach point of {obj.category} {obj.object_id} ({distance:.2f} m)")
        if goal.stalled_steps > int(self.config.agent.approach_patience_steps):
            return self._give_up(now, obj, distance, f"no progress for {goal.stalled_steps} steps")
        waypoint = next_waypoint(position, path, float(self.config.sensor.max_step_m))
        plan = step_polyline(position, path, float(self.config.sensor.max_step_m))
        self._cycles.open(now.t, position, f"approach {obj.category} {obj.object_id}", goal.reason, None,
                          now.unknown_volume_m3)
        return Action.move(waypoint, rationale=f"approach {obj.category} {obj.object_id}", look_at=obj.centroid, path=plan)

    def _give_up(self, now: StepState, obj: MapObject, distance: float, why: str) -> Action | None:
        # Close enough to count is better than walking away from it.
        if distance <= 1.5 * float(self.config.agent.stop_radius_m):
            return self._finish(now, f"stopping {distance:.2f} m from {obj.category} {obj.object_id}: {why}")
        self._log.fail(f"cannot reach localized {obj.category} {obj.object_id} ({why}); exploring again")
        self._given_up.add(int(obj.object_id))
        self.goal = None
        self._log.decision("target", None, f"gave up {obj.category} {obj.object_id}: {why}", gave_up=int(obj.object_id))
        return None

    def _approach_path(self, position: np.ndarray, obj: MapObject) -> tuple[np.ndarray | None, list[np.ndarray] | None]:
        """A navigable point near the object with the shortest path from the agent, and that path.

        Candidates: the nearest navigable point to the centroid and a ring of points around the
        object's box (a target behind a wall gets approached from its own side of the wall).
        """
        navmap = self._map.navmap
        centroid = np.asarray(obj.centroid, dtype=np.float64)
        half = 0.5 * np.maximum(np.asarray(obj.size, dtype=np.float64)[[0, 2]], 0.0)
        radius = float(np.linalg.norm(half)) + 0.45
        candidates: list[np.ndarray] = []
        unseen: list[np.ndarray] = []  # ring points on floor the map has not seen yet
        nearest = navmap.nearest_navigable(centroid)
        if nearest is not None:
            candidates.append(np.asarray(nearest, dtype=np.float64))
        for angle in np.linspace(0.0, 2 * math.pi, 16, endpoint=False):
            p = centroid.copy()
            p[0] += radius * math.cos(angle)
            p[2] += radius * math.sin(angle)
            p[1] = position[1]
            if navmap.is_navigable(p):
                candidates.append(p)
            elif unexplored(navmap, p):
                unseen.append(p)
        if not candidates and not unseen:
            return None, None
        if not candidates:
            candidates = unseen[:1]
        points = np.array(candidates)
        dist = np.asarray(navmap.distances_from(position, points), dtype=np.float64)
        # prefer points that see the object, then the shortest walk
        blind = np.array([0 if line_of_sight(navmap, p, obj) else 1 for p in points])
        for i in np.lexsort((dist, blind)):
            if not np.isfinite(dist[i]):
                continue
            path = navmap.plan_path(position, points[i])
            if path_reaches(path, points[i], 0.3):
                return points[i], [np.asarray(p, dtype=np.float64) for p in path]
        # Seen from afar across unexplored floor: head there through unknown space (optimistic
        # planning, as a robot would), the map fills in on the way.
        pool = np.array(candidates + unseen)
        euclid = np.array([floor_distance(position, p) for p in pool])
        for i in np.argsort(euclid)[:4]:
            path = navmap.plan_path(position, pool[i], allow_unknown=True)
            if path_reaches(path, pool[i], 0.3):
                return pool[i], [np.asarray(p, dtype=np.float64) for p in path]
        return None, None
