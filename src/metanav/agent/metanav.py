"""The MetaNav agent: the perception–planning–reflection loop of the paper's Algorithm 1.

One step (``act``) is::

    perceive   detections for every view → D1 update of the spatial memory (TSDF, frontiers, M_sem)
    Phase 1    known-target navigation: ask the backend whether the goal is localized in M_sem; if so,
               walk to a navigable point near it (no frontier evaluation) and STOP / ANSWER there
    Phase 2    stagnation detection on the unknown-volume gain (Eq. 5) → reflection R_t
    Phase 3    frontier selection: one batched scoring call at replan points, f* = argmax U (Eq. 3),
               then N_replan steps toward f* without a model call, ≤ max_step_m per step along a path
               planned on the agent's own navigable map
    Phase 4    memory update: P_visited every step; one ⟨position, action, rationale⟩ entry per planning
               cycle into B_st (summarized into S_lt when it holds K entries)

Every baseline and ablation is a configuration of this one class (``configs/agents/*.yaml``).
The agent sees only observations, detections and its own map; it never touches the simulator.
"""

from __future__ import annotations

import itertools
import math
import time
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from metanav.agent.base import AgentReport, MapSnapshot
from metanav.planning.planner import FrontierPlanner
from metanav.reasoning.base import (
    AnswerRequest,
    FrontierScoringRequest,
    ReasoningBackend,
    TargetCheckRequest,
)
from metanav.reflection.memory import EpisodicMemory
from metanav.reflection.reflector import Reflector, make_summarizer
from metanav.reflection.stagnation import StagnationDetector
from metanav.types import (
    Action,
    ActionKind,
    CameraIntrinsics,
    Detection,
    EpisodicEntry,
    FrontierRegion,
    GoalType,
    Instruction,
    MapObject,
    Observation,
    Pose,
)

# Latency keys of the map's own per-update timings that the report keeps (paper Table 6, Design 1).
_MAP_TIMINGS = ("projection", "fusion", "frontiers", "semantic", "navmap")
_BLOCKED_LIMIT = 2  # consecutive blocked moves before the waypoint counts as unreachable
# A path must end this close to the waypoint: approach points are navigable cells, paths snap to cell
# centres (0.1 m), so 0.5 m only rejects paths that stop short at a wall.
_PATH_TOLERANCE_M = 0.5


@dataclass
class _GoalState:
    """The localized target of Phase 1 (an object of M_sem) and the progress toward it."""

    object_id: int
    since_step: int
    reason: str
    best_distance: float = math.inf
    stalled_steps: int = 0


def _floor_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(np.asarray(a, dtype=np.float64)[[0, 2]] - np.asarray(b, dtype=np.float64)[[0, 2]]))


def _distance_to_box(position: np.ndarray, obj: MapObject) -> float:
    """2D distance from a position to the object's bounding box on the floor (0 inside it)."""
    p = np.asarray(position, dtype=np.float64)[[0, 2]]
    lo = np.minimum(obj.bbox_min, obj.bbox_max)[[0, 2]]
    hi = np.maximum(obj.bbox_min, obj.bbox_max)[[0, 2]]
    return float(np.linalg.norm(p - np.clip(p, lo, hi)))


def line_of_sight(navmap: Any, position: np.ndarray, obj: MapObject, margin_m: float = 0.15) -> bool:
    """No obstacle cell of the agent's 2D map between ``position`` and the object's box.

    Cells inside the object's own box (plus ``margin_m``) do not count. The 2D obstacle map holds
    everything up to the agent's height, so this is conservative (a sofa in between blocks it even
    though a camera at 1.5 m would look over it): a point that passes sees the object.
    """
    obstacle = getattr(navmap, "obstacle", None)
    if obstacle is None:
        return True
    p = np.asarray(position, dtype=np.float64)[[0, 2]]
    lo = np.minimum(obj.bbox_min, obj.bbox_max)[[0, 2]]
    hi = np.maximum(obj.bbox_min, obj.bbox_max)[[0, 2]]
    q = np.clip(p, lo, hi)
    res = float(navmap.resolution_m)
    n = max(2, int(np.linalg.norm(q - p) / (0.5 * res)) + 1)
    pts = p[None, :] + (q - p)[None, :] * np.linspace(0.0, 1.0, n)[:, None]
    inside = np.all((pts >= lo - margin_m) & (pts <= hi + margin_m), axis=1)
    pts = pts[~inside]
    if not len(pts):
        return True
    i = np.floor((pts[:, 0] - navmap.origin_xz[0]) / res).astype(int)
    k = np.floor((pts[:, 1] - navmap.origin_xz[1]) / res).astype(int)
    ok = (i >= 0) & (i < obstacle.shape[0]) & (k >= 0) & (k < obstacle.shape[1])
    return not bool(np.asarray(obstacle)[i[ok], k[ok]].any())


def _unexplored(navmap: Any, point: np.ndarray) -> bool:
    """The point's floor cell is outside the explored map and not next to a known obstacle."""
    explored = getattr(navmap, "explored", None)
    inflated = getattr(navmap, "inflated", None)
    if explored is None:
        return False
    i, k = navmap.world_to_cell(point)
    if not (0 <= i < explored.shape[0] and 0 <= k < explored.shape[1]):
        return True
    return not bool(explored[i, k]) and not (inflated is not None and bool(inflated[i, k]))


def path_reaches(path: Sequence[np.ndarray] | None, goal: np.ndarray, tolerance_m: float) -> bool:
    """True when a planned path ends within ``tolerance_m`` (floor) of ``goal``.

    The agent's navmap returns a path to the reachable cell nearest an unreachable goal, so "is there
    a path" means "does it end where we wanted to go".
    """
    return bool(path) and _floor_distance(np.asarray(path[-1]), goal) <= tolerance_m  # type: ignore[index]


def walk_along(path: Sequence[np.ndarray], max_distance: float) -> np.ndarray:
    """The point ``max_distance`` metres along a polyline (floor distance), or its end."""
    pts = [np.asarray(p, dtype=np.float64) for p in path]
    if not pts:
        raise ValueError("cannot walk along an empty path")
    left = float(max_distance)
    for a, b in itertools.pairwise(pts):
        seg = _floor_distance(a, b)
        if seg >= left and seg > 1e-9:
            return a + (b - a) * (left / seg)
        left -= seg
    return pts[-1].copy()


class MetaNavAgent:
    """Algorithm 1 with the configured variant; implements ``metanav.agent.base.NavigationAgent``."""

    def __init__(self, config: Any, perception: Any, reasoning: ReasoningBackend, spatial_memory: Any = None) -> None:
        from metanav.planning.planner import validate_config

        validate_config(config.planner)
        _validate(config)
        self.config = config
        self.perception = perception
        self.backend = reasoning
        if spatial_memory is None:
            from metanav.mapping import SpatialMemory

            spatial_memory = SpatialMemory(config.mapping)
        self.map = spatial_memory
        rc = config.reflection
        use_summary = bool(rc.summarize and rc.episodic_memory)
        self.memory = EpisodicMemory(
            rc.buffer_size,
            make_summarizer(reasoning, lambda: self._instruction, lambda: self._t) if use_summary else None,
        )
        self.stagnation = StagnationDetector(rc.epsilon_gain_m3, rc.n_stag, rc.t_cool)
        self.reflector = Reflector(reasoning, rc)
        needs_scores = config.planner.selection in ("utility", "greedy")
        self.planner = FrontierPlanner(config.planner, self._score_frontiers if needs_scores else None)
        self._instruction: Instruction | None = None
        self._t = -1
        self._new_episode_state()
        self._new_subtask_state()

    # ---------------------------------------------------------------------------------------------
    # NavigationAgent interface
    # ---------------------------------------------------------------------------------------------
    def reset(self, instruction: Instruction, new_episode: bool) -> None:
        """Start a subtask; ``new_episode=False`` keeps map, P_visited, B_st and S_lt (GOAT chains)."""
        if not isinstance(instruction, Instruction):
            raise TypeError(f"reset needs an Instruction, got {type(instruction).__name__}")
        if new_episode or self._instruction is None:
            self.map.reset()
            self.memory.clear()
            self.stagnation.reset()
            self.reflector.clear(forget_history=True)
            self._t = -1
            self._new_episode_state()
            seed = zlib.crc32(f"{self.config.planner.random_seed}|{instruction.episode_id}".encode())
            self.planner.reseed(seed)
        else:
            # A new goal: the old reflection was about the old goal, and f* must be re-evaluated.
            self.reflector.clear(forget_history=False)
        self.planner.reset()
        self._instruction = instruction
        self._new_subtask_state()
        self.backend.ledger.reset()
        self._goal_detections = self._image_goal_categories(instruction)

    def act(self, observations: list[Observation]) -> Action:
        """Decide one step from this step's views (Algorithm 1, phases 1–4)."""
        if self._instruction is None:
            raise RuntimeError("act() called before reset(instruction, new_episode)")
        if not observations:
            raise ValueError("act() needs at least one observation")
        for obs in observations:
            if not isinstance(obs, Observation):
                raise TypeError(f"observations must be Observation objects, got {type(obs).__name__}")
        started = time.perf_counter()
        self._t += 1
        self._k += 1
        position = np.asarray(observations[0].agent_pose.position, dtype=np.float64).copy()
        self._track_motion(position)
        self._report.trajectory.append(position.copy())
        self._perceive(observations)
        self.memory.add_footprint(position, self._t)  # P_visited ← P_visited ∪ {p_t}
        self._last_views = [o.rgb for o in observations]
        action = self._decide(position)
        self._remember_action(position, action)
        self._add_latency("step", (time.perf_counter() - started) * 1000.0)
        return action

    def report(self) -> AgentReport:
        """Calls by kind (from the backend's ledger), latency per component, decisions, failures."""
        snap = self.backend.ledger.snapshot()
        rep = self._report
        rep.calls = {k: int(v) for k, v in snap.calls.items()}
        rep.repaired_answers = int(snap.total_repaired)
        rep.fallback_answers = int(snap.total_fallback)
        latency = {k: list(v) for k, v in self._latency.items()}
        latency["vlm"] = list(snap.latency_ms.get("navigation", []))
        latency["reflection"] = list(snap.latency_ms.get("reflection", [])) + list(snap.latency_ms.get("summary", []))
        for kind in ("target_check", "answer"):
            if snap.latency_ms.get(kind):
                latency[kind] = list(snap.latency_ms[kind])
        for key in ("projection", "fusion", "scoring"):
            latency.setdefault(key, [])
        rep.latency_ms = latency
        fell_back = [f"{kind}: {n} call(s) fell back to the documented default" for kind, n in sorted(snap.fallback.items())]
        rep.failures = list(self._failures) + fell_back
        rep.reflections = list(self.reflector.history[self._reflections_at_reset:])
        return rep

    def snapshot(self) -> MapSnapshot:
        return self.map.snapshot()

    def diagnostics(self) -> dict[str, float]:
        """Wandering measures the agent itself can see: waypoint flip-flops (A→B→A), reflections,
        blocked moves. (Revisit rate, oscillations and path redundancy come from the trajectory and
        are computed by the evaluation harness.)"""
        return {
            "waypoint_flip_flops": float(self.planner.flip_flops()),
            "reflections": float(len(self.reflector.history)),
            "summaries": float(self.memory.num_summaries),
            "blocked_moves": float(self._blocked_total),
            "replans": float(len(self.planner.history)),
        }

    # ---------------------------------------------------------------------------------------------
    # State
    # ---------------------------------------------------------------------------------------------
    def _new_episode_state(self) -> None:
        self._open_entry: EpisodicEntry | None = None
        self._open_entry_volume: float | None = None
        self._blocked_total = 0

    def _new_subtask_state(self) -> None:
        self._k = 0
        self._report = AgentReport()
        self._latency: dict[str, list[float]] = {}
        self._failures: list[str] = []
        self._goal: _GoalState | None = None
        self._given_up: set[int] = set()
        self._checked_signature: frozenset[tuple[int, str]] | None = None
        self._last_check_step: int | None = None
        self._last_move: tuple[np.ndarray, np.ndarray] | None = None  # (from, commanded target)
        self._blocked_run = 0
        self._no_frontier_steps = 0
        self._frontiers: list[FrontierRegion] = []
        self._objects: list[MapObject] = []
        self._volume = 0.0
        self._last_views: list[np.ndarray] = []
        self._reflections_at_reset = len(self.reflector.history)
        self._goal_detections: list[str] = []

    def _add_latency(self, key: str, ms: float) -> None:
        self._latency.setdefault(key, []).append(float(ms))

    def _fail(self, message: str) -> None:
        self._failures.append(f"step {self._t}: {message}")

    def _decision(self, phase: str, winner: Any, why: str, **extra: Any) -> None:
        entry = {"step": self._t, "phase": phase, "winner": winner, "why": why}
        entry.update(extra)
        self._report.decisions.append(entry)

    # ---------------------------------------------------------------------------------------------
    # Perception and D1
    # ---------------------------------------------------------------------------------------------
    def _perceive(self, observations: list[Observation]) -> None:
        t0 = time.perf_counter()
        detections = [self.perception.detect(obs) for obs in observations]
        self._add_latency("perception", (time.perf_counter() - t0) * 1000.0)
        if not self.config.agent.spatial_memory:
            self.map.reset()  # "w/o spatial memory": only this step's views make the map
            # object ids restart with every rebuild, so a target must be localized again each step
            self._goal = None
            self._checked_signature = None
            self._last_check_step = None
        self.map.update(observations, detections)
        timings = dict(getattr(self.map, "timings_ms", {}) or {})
        for key in _MAP_TIMINGS:
            if key in timings:
                self._add_latency(key, float(timings[key]))
        self._frontiers = list(self.map.frontiers())
        self._objects = list(self.map.objects())
        self._volume = float(self.map.unknown_volume_m3())

    def _image_goal_categories(self, instruction: Instruction) -> list[str]:
        """What perception sees in an image goal, as text context for the backend (GOAT image tasks)."""
        if instruction.goal_type != GoalType.IMAGE or instruction.image is None:
            return []
        image = np.asarray(instruction.image)
        if image.ndim != 3 or image.shape[2] != 3:
            self._failures.append(f"image goal has shape {image.shape}, expected (H, W, 3): no detections")
            return []
        h, w = image.shape[:2]
        intrinsics = instruction.image_intrinsics
        if intrinsics is None or (intrinsics.width, intrinsics.height) != (w, h):
            intrinsics = CameraIntrinsics.from_hfov(w, h, float(getattr(self.config.sensor, "hfov_deg", 90.0)))
        # the goal picture is pixels only (GOAT-Bench): no semantic channel, so ground-truth
        # perception cannot read it; an RGB detector can
        obs = Observation(
            rgb=image.astype(np.uint8, copy=False),
            depth=np.zeros((h, w), dtype=np.float32),
            intrinsics=intrinsics,
            camera_pose=np.eye(4),
            agent_pose=Pose.from_yaw(np.zeros(3), 0.0),
        )
        try:
            detections = self.perception.detect(obs)
        except ValueError as exc:  # gt perception: the goal picture has no semantic channel
            self._failures.append(f"perception could not read the goal image ({exc}): scoring without it")
            return []
        ranked = sorted(detections, key=lambda d: _image_goal_rank(d, w, h))
        return list(dict.fromkeys(d.category for d in ranked))

    # ---------------------------------------------------------------------------------------------
    # The decision of one step
    # ---------------------------------------------------------------------------------------------
    def _decide(self, position: np.ndarray) -> Action:
        instruction = self._instruction
        assert instruction is not None
        is_question = instruction.goal_type == GoalType.QUESTION
        if is_question and self._k >= int(self.config.agent.max_steps):
            return self._finish(position, "step budget spent: answering from what the map holds")
        # Phase 1: known-target navigation
        if self.config.agent.known_target:
            action = self._phase1(position)
            if action is not None:
                self.stagnation.rebase(self._volume)
                return action
        # Phase 2: stagnation detection and reflection
        if self.config.reflection.enabled and self.stagnation.update(self._volume, self._t):
            self._reflect(position)
        # Phase 3: history-aware frontier selection (+ fixed-interval execution)
        return self._phase3(position)

    # ---- Phase 1 ----------------------------------------------------------------------------------
    def _phase1(self, position: np.ndarray) -> Action | None:
        instruction = self._instruction
        assert instruction is not None
        candidates = [o for o in self._objects if int(o.object_id) not in self._given_up]
        if self._goal is None and candidates:
            signature = frozenset((int(o.object_id), str(o.category)) for o in candidates)
            interval = int(self.config.agent.target_check_interval) or int(self.config.planner.replan_interval)
            due = self._last_check_step is None or self._t - self._last_check_step >= interval
            if signature != self._checked_signature and due:  # M_sem changed: ask again
                self._checked_signature = signature
                self._last_check_step = self._t
                result = self.backend.check_target(
                    TargetCheckRequest(
                        instruction=instruction,
                        objects=candidates,
                        agent_position=position,
                        recent_views=list(self._last_views),
                        goal_detections=list(self._goal_detections),
                        step=self._t,
                    )
                )
                ids = {int(o.object_id) for o in candidates}
                if result.found and result.object_id is not None and int(result.object_id) in ids:
                    self._goal = _GoalState(int(result.object_id), self._t, result.reason)
                    self._decision(
                        "target", int(result.object_id),
                        f"target localized in M_sem (confidence {result.confidence:.2f}): {result.reason}",
                    )
                elif result.found:
                    self._fail(f"target check named object {result.object_id}, which is not in the map")
        if self._goal is None:
            return None
        return self._approach_goal(position)

    def _approach_goal(self, position: np.ndarray) -> Action | None:
        goal = self._goal
        assert goal is not None
        obj = next((o for o in self._objects if int(o.object_id) == goal.object_id), None)
        if obj is None:
            self._fail(f"localized object {goal.object_id} left the map (merged, pruned or rebuilt); re-checking")
            self._goal = None
            self._checked_signature = None
            self._last_check_step = None  # ask again at once: the target may be there under a new id
            return self._phase1(position)
        distance = _distance_to_box(position, obj)
        navmap = self.map.navmap
        if distance <= float(self.config.agent.stop_radius_m) and line_of_sight(navmap, position, obj):
            return self._finish(position, f"within {distance:.2f} m of {obj.category} {obj.object_id}, in view")
        if distance < goal.best_distance - 0.1:
            goal.best_distance, goal.stalled_steps = distance, 0
        else:
            goal.stalled_steps += 1
        approach, path = self._approach_path(position, obj)
        if path is None or approach is None:
            return self._give_up_goal(position, obj, distance, "no path to it on the agent's map")
        at_approach = _floor_distance(position, approach) <= 0.25
        if at_approach and (distance <= 1.5 * float(self.config.agent.stop_radius_m) or goal.stalled_steps > 1):
            return self._finish(
                position, f"at the best approach point of {obj.category} {obj.object_id} ({distance:.2f} m)"
            )
        if goal.stalled_steps > int(self.config.agent.approach_patience_steps):
            return self._give_up_goal(position, obj, distance, f"no progress for {goal.stalled_steps} steps")
        waypoint = self._next_waypoint(position, path)
        self._open_cycle(position, f"approach {obj.category} {obj.object_id}", goal.reason, None)
        return Action.move(waypoint, rationale=f"approach {obj.category} {obj.object_id}", look_at=obj.centroid)

    def _give_up_goal(self, position: np.ndarray, obj: MapObject, distance: float, why: str) -> Action | None:
        # Close enough to count is better than walking away from it.
        if distance <= 1.5 * float(self.config.agent.stop_radius_m):
            return self._finish(position, f"stopping {distance:.2f} m from {obj.category} {obj.object_id}: {why}")
        self._fail(f"cannot reach localized {obj.category} {obj.object_id} ({why}); exploring again")
        self._given_up.add(int(obj.object_id))
        self._goal = None
        self._decision("target", None, f"gave up {obj.category} {obj.object_id}: {why}")
        return None

    def _approach_path(self, position: np.ndarray, obj: MapObject) -> tuple[np.ndarray | None, list[np.ndarray] | None]:
        """A navigable point near the object with the shortest path from the agent, and that path.

        Candidates: the nearest navigable point to the centroid and a ring of points around the
        object's box (a target behind a wall gets approached from its own side of the wall).
        """
        navmap = self.map.navmap
        centroid = np.asarray(obj.centroid, dtype=np.float64)
        half = 0.5 * np.maximum(np.asarray(obj.size, dtype=np.float64)[[0, 2]], 0.0)
        radius = float(np.linalg.norm(half)) + 0.45
        candidates: list[np.ndarray] = []
        unexplored: list[np.ndarray] = []  # ring points on floor the map has not seen yet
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
            elif _unexplored(navmap, p):
                unexplored.append(p)
        if not candidates and not unexplored:
            return None, None
        if not candidates:
            candidates = unexplored[:1]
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
        pool = np.array(candidates + unexplored)
        euclid = np.array([_floor_distance(position, p) for p in pool])
        for i in np.argsort(euclid)[:4]:
            path = navmap.plan_path(position, pool[i], allow_unknown=True)
            if path_reaches(path, pool[i], 0.3):
                return pool[i], [np.asarray(p, dtype=np.float64) for p in path]
        return None, None

    # ---- Phase 2 ----------------------------------------------------------------------------------
    def _reflect(self, position: np.ndarray) -> None:
        instruction = self._instruction
        assert instruction is not None
        request = self.reflector.build_request(
            instruction,
            self.memory,
            self._open_entry,
            self._frontiers,
            position,
            self.stagnation.gains[-max(self.config.reflection.n_stag, 1) * 2 :],
            self._objects,
            self._t,
        )
        result = self.reflector.reflect(request)
        r = result.reflection
        self._decision(
            "reflection", None, r.as_prompt_text(), status=result.status,
            avoid_regions=[list(map(float, a)) for a in r.avoid_regions], try_frontier_ids=list(r.try_frontier_ids),
        )
        # The paper "pauses heuristic planning": the new R_t takes effect at once, not N_replan later.
        self.planner.force_replan("reflection")

    # ---- Phase 3 ----------------------------------------------------------------------------------
    def _score_frontiers(self, frontiers: Sequence[FrontierRegion]) -> tuple[dict[int, float], str]:
        """The batched scoring call (ledger kind "navigation"), with P_prompt of Algorithm 1."""
        instruction = self._instruction
        assert instruction is not None
        rc = self.config.reflection
        use_memory = bool(rc.episodic_memory)
        context: dict[int, list[MapObject]] = {}
        frontier_context = getattr(self.map, "frontier_context", None)
        if callable(frontier_context):
            context = {int(f.region_id): list(frontier_context(f)) for f in frontiers}
        request = FrontierScoringRequest(
            instruction=instruction,
            frontiers=list(frontiers),
            objects=list(self._objects),
            agent_position=self._report.trajectory[-1],
            frontier_context=context,
            short_term=self.memory.entries if use_memory else [],
            long_term_summary=self.memory.long_term if use_memory else "",
            reflection=self.reflector.active if rc.enabled else None,
            goal_detections=list(self._goal_detections),
            step=self._t,
        )
        result = self.backend.score_frontiers(request)
        return dict(result.scores), result.rationale

    def _phase3(self, position: np.ndarray) -> Action:
        navmap = self.map.navmap
        for _ in range(4):  # a chosen waypoint without a path is marked; the next best is tried
            decision = self.planner.step(
                self._t, position, self._frontiers, navmap, self.memory.visited, self.memory.visit_steps
            )
            if decision is None:
                return self._explore_without_frontiers(position)
            t0 = time.perf_counter()
            path = navmap.plan_path(position, decision.target)
            self._add_latency("path", (time.perf_counter() - t0) * 1000.0)
            if path_reaches(path, decision.target, _PATH_TOLERANCE_M):
                break
            self._fail(f"frontier {decision.frontier_id} has no path on the agent's map; picking the next")
            self.planner.mark_unreachable(decision.frontier_id, self._t)
        else:
            return self._explore_without_frontiers(position)
        self._no_frontier_steps = 0
        if decision.step == self._t:  # a new choice of f*: log it (Phase 4 entry opens)
            where = {str(f.region_id): [round(float(f.centroid[0]), 2), round(float(f.centroid[2]), 2)]
                     for f in self._frontiers}
            self._report.decisions.append({**decision.to_dict(), "frontier_xz": where})  # x, z of every candidate (run page)
            if self.planner.scoring_ms:
                self._add_latency("scoring", self.planner.scoring_ms[-1])
            self._open_cycle(
                position,
                f"go to frontier {decision.frontier_id} at ({decision.target[0]:.1f}, {decision.target[2]:.1f})",
                decision.rationale,
                decision.frontier_id,
            )
        waypoint = self._next_waypoint(position, path)
        return Action.move(waypoint, rationale=decision.rationale, look_at=decision.look_at)

    def _explore_without_frontiers(self, position: np.ndarray) -> Action:
        """No usable frontier: look toward the largest unknown direction, then end gracefully."""
        self._no_frontier_steps += 1
        patience = int(self.config.agent.empty_frontier_patience)
        if self._no_frontier_steps > patience:
            self._fail(f"no reachable frontier for {self._no_frontier_steps} steps: ending the subtask")
            return self._finish(position, "nothing left to explore")
        direction = self._unknown_direction(position)
        step = float(self.config.sensor.max_step_m)
        goal = position + step * direction
        target = position.copy()
        navmap = self.map.navmap
        if navmap.is_navigable(goal):
            path = navmap.plan_path(position, goal)
            if path_reaches(path, goal, _PATH_TOLERANCE_M):
                target = self._next_waypoint(position, path)
        look = position + 3.0 * direction
        why = f"no usable frontier ({self._no_frontier_steps}/{patience}): looking toward the largest unknown area"
        self._decision("explore", None, why, direction=[round(float(direction[0]), 3), round(float(direction[2]), 3)])
        self._open_cycle(position, "look around (no frontier)", why, None)
        return Action.move(target, rationale=why, look_at=look)

    def _unknown_direction(self, position: np.ndarray) -> np.ndarray:
        """Unit floor direction of the 45° sector with the most unexplored cells within 5 m.

        Falls back to turning 120° per try when the map has no unexplored cells nearby (each step's
        views then cover new directions).
        """
        navmap = self.map.navmap
        explored = np.asarray(getattr(navmap, "explored", np.zeros((0, 0), dtype=bool)))
        if explored.size:
            res = float(navmap.resolution_m)
            ii, kk = np.nonzero(~explored)  # [i, k] = [along x, along z]
            if ii.size:
                dx = navmap.origin_xz[0] + (ii + 0.5) * res - position[0]
                dz = navmap.origin_xz[1] + (kk + 0.5) * res - position[2]
                near = dx * dx + dz * dz <= 25.0
                if near.any():
                    angles = np.arctan2(dz[near], dx[near])
                    sector = ((angles + math.pi) // (math.pi / 4)).astype(int) % 8
                    best = int(np.bincount(sector, minlength=8).argmax())
                    a = -math.pi + (best + 0.5) * math.pi / 4
                    return np.array([math.cos(a), 0.0, math.sin(a)])
        a = (self._no_frontier_steps * 2.0 * math.pi) / 3.0
        return np.array([math.cos(a), 0.0, math.sin(a)])

    def _next_waypoint(self, position: np.ndarray, path: Sequence[np.ndarray]) -> np.ndarray:
        """≤ max_step_m along the planned path, from the agent's exact position (the path starts at
        its cell centre); the height stays the agent's."""
        pts = [np.asarray(position, dtype=np.float64)] + [np.asarray(p, dtype=np.float64) for p in path[1:]]
        waypoint = walk_along(pts, float(self.config.sensor.max_step_m))
        waypoint[1] = position[1]
        return waypoint

    # ---- stopping and answering -------------------------------------------------------------------
    def _finish(self, position: np.ndarray, why: str) -> Action:
        """STOP (object goals: the position is scored) or ANSWER (EQA)."""
        instruction = self._instruction
        assert instruction is not None
        if instruction.goal_type == GoalType.QUESTION:
            views = list(self._last_views)
            if self._goal is not None:
                obj = next((o for o in self._objects if int(o.object_id) == self._goal.object_id), None)
                if obj is not None and obj.best_view is not None:
                    views.insert(0, obj.best_view)
            result = self.backend.answer(
                AnswerRequest(
                    instruction=instruction,
                    objects=list(self._objects),
                    views=views,
                    agent_position=position,
                    long_term_summary=self.memory.long_term if self.config.reflection.episodic_memory else "",
                    step=self._t,
                )
            )
            self._report.answer = result.text
            self._decision("answer", None, f"{why}; answer: {result.text}", status=result.status)
            return Action(ActionKind.ANSWER, answer=result.text, rationale=why)
        self._decision("stop", None, why)
        return Action.stop(why)

    # ---- Phase 4 and motion bookkeeping ---------------------------------------------------------
    def _open_cycle(self, position: np.ndarray, action: str, rationale: str, frontier_id: int | None) -> None:
        """Close the previous planning cycle into B_st and open a new one (Algorithm 1, Phase 4).

        One entry per planning cycle (the segment τ_t executed toward one waypoint), with the unknown
        volume the segment revealed; repeated steps of the same cycle add footprints only.
        """
        cur = self._open_entry
        if cur is not None and cur.action == action and cur.frontier_id == frontier_id:
            return
        self._close_cycle()
        self._open_entry = EpisodicEntry(
            step=self._t, position=np.asarray(position, dtype=np.float64).copy(), action=action,
            rationale=rationale[:500], frontier_id=frontier_id,
        )
        self._open_entry_volume = self._volume

    def _close_cycle(self) -> None:
        cur = self._open_entry
        if cur is None:
            return
        if self._open_entry_volume is not None:
            cur.unknown_gain = round(float(self._open_entry_volume - self._volume), 3)
        self._open_entry = None
        if not self.config.reflection.episodic_memory:
            return
        if self.memory.add(cur):  # B_st was full: summarized into S_lt (latency: the ledger's)
            self._decision("summary", None, self.memory.long_term[:300])

    def _remember_action(self, position: np.ndarray, action: Action) -> None:
        if action.kind == ActionKind.MOVE and action.target is not None:
            self._last_move = (position.copy(), np.asarray(action.target, dtype=np.float64).copy())
        else:
            self._last_move = None
            self._close_cycle()

    def _track_motion(self, position: np.ndarray) -> None:
        """Blocked-move detection from the agent's own pose (it never sees the env's StepResult).

        A move is *blocked* when the agent ended far from the waypoint it commanded: it did not
        move, or the world sent it elsewhere (the agent's map showed a way the real world lacks).
        Two in a row make the current waypoint unreachable for a while.
        """
        if self._last_move is None:
            return
        start, target = self._last_move
        wanted = min(_floor_distance(start, target), float(self.config.sensor.max_step_m))
        missed = _floor_distance(position, target)
        if wanted > 0.2 and missed > max(0.25, 0.5 * wanted):
            self._blocked_run += 1
            self._blocked_total += 1
        else:
            self._blocked_run = 0
        if self._blocked_run >= _BLOCKED_LIMIT:
            self._blocked_run = 0
            cur = self.planner.current
            if self._goal is not None:
                self._goal.stalled_steps = int(self.config.agent.approach_patience_steps) + 1
            elif cur is not None:
                self._fail(f"blocked {_BLOCKED_LIMIT} times on the way to frontier {cur.frontier_id}")
                self.planner.mark_unreachable(cur.frontier_id, self._t)


def _validate(config: Any) -> None:
    ac, rc = config.agent, config.reflection
    if int(ac.target_check_interval) < 0:
        raise ValueError(f"agent.target_check_interval must be >= 0, got {ac.target_check_interval}")
    if int(ac.max_steps) < 1:
        raise ValueError(f"agent.max_steps must be positive, got {ac.max_steps}")
    if float(ac.stop_radius_m) <= 0:
        raise ValueError(f"agent.stop_radius_m must be positive, got {ac.stop_radius_m}")
    if int(rc.buffer_size) < 1:
        raise ValueError(f"reflection.buffer_size (K) must be at least 1, got {rc.buffer_size}")
    if float(config.sensor.max_step_m) <= 0:
        raise ValueError(f"sensor.max_step_m must be positive, got {config.sensor.max_step_m}")


def _image_goal_rank(detection: Detection, width: int, height: int) -> float:
    """Sort key for detections of an image goal: lower = more likely the goal object.

    GOAT-style goal pictures are taken looking at the goal, so it sits near the image centre; larger
    furniture around it often covers more pixels. Distance of the mask centroid from the centre (in
    half-widths) dominates, with the covered fraction and the confidence as tie-breakers. On embedded
    GOAT houses this names the goal's category first for 8 of 8 image goals, against 2 of 8 when
    ranking by mask area alone.
    """
    ys, xs = np.nonzero(detection.mask)
    if len(xs) == 0:
        return float("inf")
    off_centre = float(np.hypot(xs.mean() - width / 2.0, ys.mean() - height / 2.0)) / (width / 2.0)
    coverage = len(xs) / float(width * height)
    return off_centre - coverage - 0.1 * float(detection.confidence)
