"""Algorithm 1, Phase 1: known-target navigation and the approach to a localized target.

When M_sem changed since the last check (and a planning cycle has passed), the backend is asked
whether the goal is one of the mapped objects (ledger kind "target_check"). A localized target is
approached along a path on the agent's own map, re-planned every step as the map grows — to the
navigable cell nearest the object's mapped *surface* (its box, not its centroid) that sees it, or
optimistically through unexplored floor when it was seen from afar — and the subtask ends (STOP /
ANSWER) within ``agent.stop_radius_m`` of the box in view, or at the approach point when that is
within ``FINISH_MARGIN`` × the radius. It never stops far from the target: a target the agent cannot
get closer to is given up after ``agent.approach_patience_steps`` (stopping only when already
within the stop radius), exploration (Phase 3) resumes, and the object may be localized again
``RETRY_AFTER_STEPS`` later.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from metanav.agent.cycles import PlanningCycles
from metanav.agent.geometry import (
    cells_near_box,
    distance_to_box,
    floor_distance,
    line_of_sight,
    next_waypoint,
    path_reaches,
    step_polyline,
)
from metanav.agent.subtask import Finish, StepState, SubtaskLog
from metanav.reasoning.base import ReasoningBackend, TargetCheckRequest
from metanav.types import Action, MapObject

# The approach goal: a navigable cell this close (m, floor) to the object's mapped box, or as close as
# the map allows plus APPROACH_SLACK_M. Navigable cells keep the agent radius + half a cell (0.23 m)
# from obstacles, so 0.5 m leaves a few rings of cells to choose the shortest walk from.
APPROACH_GAP_M = 0.5
APPROACH_SLACK_M = 0.2
SEARCH_RADIUS_M = 2.0  # cells this far from the box are scanned (the last-resort progress point)
CENTRE_PULL = 0.5  # m of walking one metre nearer the object's centre is worth (the long side's middle)
MAX_CANDIDATES = 120  # approach cells whose walk is measured (evenly thinned, nearest the box first)
LOS_CHECKS = 12  # the cheapest cells tried for a line of sight
# In view within stop_radius, the agent still walks on to an approach cell that is CLOSER_BY_M nearer
# the box unless it is already within CLOSE_ENOUGH_M (one more step at most, for a surer stop).
CLOSE_ENOUGH_M = 0.6
CLOSER_BY_M = 0.15
# At the approach point and still farther than stop_radius (no line of sight, or nothing nearer is
# navigable): stop only within this multiple of stop_radius; farther, keep trying, then give up.
FINISH_MARGIN = 1.25
# A given-up target is offered to the target check again after this many steps (the map has grown:
# a door, the far side of the room may have appeared).
RETRY_AFTER_STEPS = 8


@dataclass
class GoalState:
    """The localized target of Phase 1 (an object of M_sem) and the progress toward it."""

    object_id: int
    since_step: int
    reason: str
    best_distance: float = math.inf  # closest 2D distance (m) to its box so far
    stalled_steps: int = 0  # steps without getting 0.1 m closer


@dataclass
class ApproachPlan:
    """Where the approach walks to (a floor point) and the path there on the agent's map."""

    point: np.ndarray
    path: list[np.ndarray]
    through_unknown: bool = False
    in_view: bool = False  # the point sees the object's box on the agent's 2D map (line_of_sight)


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
        self._given_up: dict[int, int] = {}  # object id -> step it was given up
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
        candidates = [o for o in now.objects if not self._resting(int(o.object_id), now.t)]
        match = now.goal_match
        if match is not None and match in {int(o.object_id) for o in candidates} and (
            self.goal is None or self.goal.object_id != int(match)
        ):
            # the goal picture matched a mapped object: localized, exactly as a text match would be; a
            # later, different match (the goal camera relocalised) replaces what was held
            self.goal = GoalState(int(match), now.t, f"the goal picture matches object {match}")
            self._log.decision("target", int(match), f"target localized by matching the goal picture (object {match})")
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

    def _resting(self, object_id: int, t: int) -> bool:
        """Given up less than RETRY_AFTER_STEPS ago: not a candidate for the target check yet."""
        since = self._given_up.get(object_id)
        return since is not None and t - since < RETRY_AFTER_STEPS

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
        distance = distance_to_box(position, obj)  # to its nearest mapped surface, not its centroid
        navmap = self._map.navmap
        stop_radius = float(self.config.agent.stop_radius_m)
        plan = self._approach_plan(position, obj, stop_radius)
        if distance <= stop_radius and line_of_sight(navmap, position, obj) and not _nearer(plan, obj, distance):
            return self._finish(now, f"within {distance:.2f} m of {obj.category} {obj.object_id}, in view")
        if distance < goal.best_distance - 0.1:
            goal.best_distance, goal.stalled_steps = distance, 0
        else:
            goal.stalled_steps += 1
        if plan is None:
            return self._give_up(now, obj, distance, "no path to it on the agent's map")
        at_approach = floor_distance(position, plan.point) <= 0.25
        if at_approach and distance <= FINISH_MARGIN * stop_radius:
            # as close as the map lets it get (a bowl in the middle of a table, a view the 2D map calls blocked)
            return self._finish(now, f"at the best approach point of {obj.category} {obj.object_id} ({distance:.2f} m)")
        if goal.stalled_steps > int(self.config.agent.approach_patience_steps):
            return self._give_up(now, obj, distance, f"no progress for {goal.stalled_steps} steps")
        if at_approach:  # arrived where the map ended; nothing nearer is known yet: wait for the map to grow
            goal.stalled_steps += 1
        waypoint = next_waypoint(position, plan.path, float(self.config.sensor.max_step_m))
        steps = step_polyline(position, plan.path, float(self.config.sensor.max_step_m))
        self._cycles.open(now.t, position, f"approach {obj.category} {obj.object_id}", goal.reason, None,
                          now.unknown_volume_m3)
        return Action.move(waypoint, rationale=f"approach {obj.category} {obj.object_id}", look_at=obj.centroid, path=steps)

    def _give_up(self, now: StepState, obj: MapObject, distance: float, why: str) -> Action | None:
        # Within the stop radius is better than walking away from it; farther, exploring again (and
        # retrying the object once the map has grown) beats ending the subtask far from the goal.
        if distance <= float(self.config.agent.stop_radius_m):
            return self._finish(now, f"stopping {distance:.2f} m from {obj.category} {obj.object_id}: {why}")
        self._log.fail(f"cannot reach localized {obj.category} {obj.object_id} ({why}); exploring again")
        self._given_up[int(obj.object_id)] = now.t
        self.goal = None
        self._log.decision("target", None, f"gave up {obj.category} {obj.object_id}: {why}", gave_up=int(obj.object_id))
        return None

    def _approach_plan(self, position: np.ndarray, obj: MapObject, stop_radius: float) -> ApproachPlan | None:
        """Where to walk to reach the object, re-planned every step as the map grows.

        1. A reachable navigable cell within ``stop_radius`` of the object's box that sees it on the 2D
           map: among the cells at most ``APPROACH_SLACK_M`` farther from the box than the nearest one
           (and within ``APPROACH_GAP_M`` of it at worst) first, else any within the radius (the
           nearest cells may be behind a wall, a counter or the back of a tv, where the benchmark's
           view points are not); then the shortest walk (+ a pull toward the object's middle).
        2. Else floor next to the box the map has not seen yet: walk there through unknown space
           (optimistic planning, as a robot would); the map fills in on the way.
        3. Else the nearest band's best cell without a view (a bowl in the middle of a table), else
           the reachable cell nearest to the box (progress; the patience decides).
        """
        navmap = self._map.navmap
        cells, gaps = cells_near_box(navmap, obj, SEARCH_RADIUS_M)
        if not len(cells):
            return None
        navigable = np.asarray(navmap.navigable)[cells[:, 0], cells[:, 1]]
        if navigable.any():
            reach = np.asarray(navmap.reachable_from(position))[cells[:, 0], cells[:, 1]]
            navigable &= reach
        blind: ApproachPlan | None = None  # the nearest band's best cell when none of it sees the object
        if navigable.any() and float(gaps[navigable].min()) <= stop_radius:
            limit = min(max(APPROACH_GAP_M, float(gaps[navigable].min()) + APPROACH_SLACK_M), stop_radius)
            band = navigable & (gaps <= limit)
            blind = self._best_cell(position, obj, cells[band])
            if blind is not None and blind.in_view:
                return blind
            # the nearest cells are on the wrong side (behind a wall, a counter, the back of a tv):
            # a reachable cell within the stop radius that sees it beats stopping blind
            seeing = self._best_cell(position, obj, cells[navigable & (gaps <= stop_radius) & ~band], only_in_view=True)
            if seeing is not None:
                return seeing
        explored = np.asarray(navmap.explored)[cells[:, 0], cells[:, 1]]
        inflated = np.asarray(navmap.inflated)[cells[:, 0], cells[:, 1]]
        unseen = ~explored & ~inflated & (gaps <= stop_radius)
        if unseen.any():
            pts = self._cell_points(navmap, cells[unseen], position)
            order = np.argsort([floor_distance(position, p) for p in pts])
            for i in order[:4]:
                path = navmap.plan_path(position, pts[i], allow_unknown=True)
                if path_reaches(path, pts[i], 0.3):
                    return ApproachPlan(pts[i], [np.asarray(p, dtype=np.float64) for p in path], through_unknown=True)
        if blind is not None:
            return blind
        if navigable.any():
            nearest = self._cell_points(navmap, cells[navigable][:1], position)[0]
            path = navmap.plan_path(position, nearest)
            if path_reaches(path, nearest, 0.3):
                return ApproachPlan(nearest, [np.asarray(p, dtype=np.float64) for p in path])
        return None

    def _best_cell(self, position: np.ndarray, obj: MapObject, cells: np.ndarray, only_in_view: bool = False) -> ApproachPlan | None:
        """Of candidate cells near the box: in view first, then walk + pull to the middle; with a path.
        ``only_in_view``: a cell that sees the object on the 2D map, or None."""
        navmap = self._map.navmap
        if not len(cells):
            return None
        if len(cells) > MAX_CANDIDATES:
            cells = cells[np.linspace(0, len(cells) - 1, MAX_CANDIDATES).astype(int)]
        pts = self._cell_points(navmap, cells, position)
        walk = np.asarray(navmap.distances_from(position, pts), dtype=np.float64)
        centre = np.array([floor_distance(p, obj.centroid) for p in pts])
        cost = walk + CENTRE_PULL * centre
        finite = np.isfinite(cost)
        if not finite.any():
            return None
        order = [int(i) for i in np.argsort(cost) if finite[i]]
        in_view = [i for i in order[:LOS_CHECKS] if line_of_sight(navmap, pts[i], obj)]
        for i in in_view + ([] if only_in_view else order[:LOS_CHECKS]):
            path = navmap.plan_path(position, pts[i])
            if path_reaches(path, pts[i], 0.3):
                return ApproachPlan(pts[i], [np.asarray(p, dtype=np.float64) for p in path], in_view=i in in_view)
        return None

    @staticmethod
    def _cell_points(navmap: Any, cells: np.ndarray, position: np.ndarray) -> np.ndarray:
        pts = np.asarray(navmap.cells_to_world(cells), dtype=np.float64)
        pts[:, 1] = position[1]
        return pts


def _nearer(plan: ApproachPlan | None, obj: MapObject, distance: float) -> bool:
    """A known, reachable approach cell is meaningfully nearer the box than ``distance`` (m), and the
    agent is not yet within CLOSE_ENOUGH_M: walk on rather than stop at the edge of the radius
    (the benchmark's view points are unknown to the agent; the nearer the surface, the surer)."""
    if distance <= CLOSE_ENOUGH_M or plan is None or plan.through_unknown:
        return False
    return distance_to_box(plan.point, obj) < distance - CLOSER_BY_M
