"""Why a subtask failed: one cause per failed navigation subtask, from what the environment knows.

The harness (never the agent) gathers evidence while a subtask runs — which goal instances the
semantic channel showed in the agent's views and how many pixels they covered, what the agent's map
M_sem held and which objects Phase 1 localized as the target — and after the subtask names exactly
one cause. The first cause whose condition holds wins, in this order:

``unreachable_goal``
    the benchmark's fault, not the agent's: no goal instance has a view point, or none can be reached
    from the subtask's start (infinite / unknown geodesic distance);
``recognised_not_reached``
    Phase 1 localized an object that is a goal instance, and the agent still ended outside the
    success radius (the approach failed, was blocked, gave up, or stopped short);
``wrong_instance``
    Phase 1 localized only objects that are not goal instances (a distractor: the detail names
    each, with the true instance it covers where the semantic channel saw one);
``mapped_not_recognised``
    M_sem held an object that is a goal instance, but the target check never picked it;
``seen_not_mapped``
    a goal instance covered at least the perception's minimum mask size in some view of the
    episode so far, but no map object ever stood for it;
``stopped_early``
    no goal instance was ever in view and the agent stopped itself (no target, nothing left to explore);
``budget_spent_exploring``
    no goal instance was ever in view and the step budget ran out while exploring (the detail gives
    the subtask's revisit rate and the share of the house's floor the agent's map covers, so a big
    house can be told from wandering).

Without a semantic channel (a habitat scene without annotations) "seen" cannot be judged: the
detail says ``"seen": null`` and the last two causes split by how the subtask ended.

A map object *is* a goal instance when it carries the goal's category (or one of its children
categories) and the goal's position — the centroid the semantic channel's depth points give, or the
benchmark's object position before it was seen — lies inside the object's floor box grown by
:data:`MATCH_MARGIN_M`. Goal instances are found in the semantic channel by the number that ends
their object id (GOAT-Bench's ``<category>_<semantic id>``; the embedded houses name their instances
the same way); an id that does not parse, or whose semantic category disagrees, is never "seen".
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from metanav.types import GoalInstance, Observation, Subtask

CAUSES: tuple[str, ...] = (
    "unreachable_goal",
    "recognised_not_reached",
    "wrong_instance",
    "mapped_not_recognised",
    "seen_not_mapped",
    "stopped_early",
    "budget_spent_exploring",
)
MATCH_MARGIN_M = 0.3  # a map object's floor box grown by this much (m) still stands for an instance inside it
_BACKPROJECT_STRIDE = 4  # every 4th pixel row and column: instance centroids need few points
_ID_SUFFIX = re.compile(r"_(\d+)$")


def semantic_id(object_id: str) -> int | None:
    """The semantic-sensor id a goal's object id ends with (``"sofa_113"`` → 113), or None."""
    found = _ID_SUFFIX.search(str(object_id))
    return int(found.group(1)) if found else None


def _same_category(a: str, b: str) -> bool:
    return a.strip().lower().replace("_", " ") == b.strip().lower().replace("_", " ")


@dataclass
class _Target:
    """An object Phase 1 localized: its map id and where the map had it at that step."""

    step: int
    map_id: int
    category: str
    box_min: np.ndarray
    box_max: np.ndarray
    centroid: np.ndarray


@dataclass
class _Seen:
    """What the semantic channel showed of one instance over the episode so far."""

    max_pixels: int = 0
    max_fraction: float = 0.0
    first_step: int | None = None  # episode step of the first view with at least the minimum mask
    point_sum: np.ndarray = field(default_factory=lambda: np.zeros(3))
    point_count: int = 0

    def centroid(self) -> np.ndarray | None:
        return self.point_sum / self.point_count if self.point_count else None


class FailureEvidence:
    """Per-episode evidence for :func:`diagnose`; the runner feeds it every step.

    ``min_pixels`` / ``min_fraction`` make a view count as "seen": the ground-truth perception's own
    minimum mask size, so "seen" means "a detector with perfect labels would have reported it".
    ``categories`` is the semantic sensor's id → category table (``env.semantic_categories()``) and
    ``floor_plan`` the true navigable cells where the environment offers them (``env.floor_plan()``).
    """

    def __init__(
        self,
        categories: dict[int, str],
        min_pixels: int,
        min_fraction: float,
        floor_plan: tuple[np.ndarray, tuple[float, float], float] | None = None,
    ) -> None:
        self.categories = {int(k): str(v) for k, v in categories.items()}
        self.min_pixels = int(min_pixels)
        self.min_fraction = float(min_fraction)
        self.floor_plan = floor_plan
        self.semantic_available = False
        self._seen: dict[int, _Seen] = {}
        self._step = -1  # the agent's step within the episode (its decisions' "step")
        self.start_subtask()

    @classmethod
    def for_env(cls, env: Any, config: Any) -> FailureEvidence:
        """Evidence for the episode ``env`` has loaded, with the perception config's minimum mask."""
        try:
            categories = dict(env.semantic_categories())
        except (RuntimeError, ValueError, NotImplementedError):  # no semantic sensor in this scene
            categories = {}
        plan = getattr(env, "floor_plan", None)
        pc = config.perception
        return cls(categories, int(getattr(pc, "min_mask_pixels", 20)), float(getattr(pc, "min_mask_fraction", 0.0)),
                   plan() if callable(plan) else None)

    def start_subtask(self) -> None:
        """A new subtask: the targets and the map are judged per subtask, the views per episode."""
        self.targets: list[_Target] = []
        self.gave_up: set[int] = set()  # map ids of targets Phase 1 gave up
        self._decisions_read = 0

    # ---- feeding -------------------------------------------------------------------------------------
    def observe(self, observations: list[Observation]) -> None:
        """The views the agent is about to act on: instance pixel counts and depth points."""
        self._step += 1
        for obs in observations:
            if obs.semantic is None:
                continue
            self.semantic_available = True
            ids = np.asarray(obs.semantic).astype(np.int64, copy=False)
            counts = np.bincount(ids.ravel()[ids.ravel() >= 0])
            total = ids.size
            threshold = max(self.min_pixels, self.min_fraction * total)
            for iid in np.nonzero(counts)[0]:
                seen = self._seen.setdefault(int(iid), _Seen())
                n = int(counts[iid])
                seen.max_pixels = max(seen.max_pixels, n)
                seen.max_fraction = max(seen.max_fraction, n / total)
                if n >= threshold and seen.first_step is None:
                    seen.first_step = self._step
            self._add_points(obs, ids)

    def _add_points(self, obs: Observation, ids: np.ndarray) -> None:
        s = _BACKPROJECT_STRIDE
        sub = ids[::s, ::s]
        depth = np.asarray(obs.depth, dtype=np.float64)[::s, ::s]
        valid = np.isfinite(depth) & (depth > 0) & (sub >= 0)
        if not valid.any():
            return
        ys, xs = np.nonzero(valid)
        d = depth[ys, xs]
        k = obs.intrinsics
        cam = np.stack([(xs * s - k.cx) / k.fx * d, (ys * s - k.cy) / k.fy * d, d], axis=1)
        world = cam @ obs.camera_pose[:3, :3].T + obs.camera_pose[:3, 3]
        labels = sub[ys, xs]
        n = int(labels.max()) + 1
        count = np.bincount(labels, minlength=n)
        sums = np.stack([np.bincount(labels, weights=world[:, j], minlength=n) for j in range(3)], axis=1)
        for iid in np.nonzero(count)[0]:
            seen = self._seen.setdefault(int(iid), _Seen())
            seen.point_sum = seen.point_sum + sums[iid]
            seen.point_count += int(count[iid])

    def after_act(self, agent: Any) -> None:
        """Read the agent's new decisions (``AgentReport.decisions``); its map is asked only when
        Phase 1 localized a target (one snapshot per localization, not per step)."""
        decisions = agent.report().decisions
        new = decisions[self._decisions_read:]
        self._decisions_read = len(decisions)
        for entry in new:
            if entry.get("phase") != "target":
                continue
            if entry.get("gave_up") is not None:
                self.gave_up.add(int(entry["gave_up"]))
            winner = entry.get("winner")
            if winner is None:
                continue
            for obj in agent.snapshot().objects:
                if int(obj.object_id) == int(winner):
                    self.targets.append(_Target(
                        int(entry.get("step", self._step)), int(winner), str(obj.category),
                        np.minimum(obj.bbox_min, obj.bbox_max), np.maximum(obj.bbox_min, obj.bbox_max),
                        np.asarray(obj.centroid, dtype=np.float64),
                    ))
                    break

    def judge(self, record: Any, subtask: Subtask, agent: Any) -> None:
        """Set ``record.failure_cause`` / ``record.failure_detail`` after the subtask (see :func:`diagnose`)."""
        if record.success is None or record.success:
            return
        record.failure_cause, record.failure_detail = diagnose(
            self, subtask, success=record.success, stopped=record.stopped,
            shortest_path_m=record.shortest_path_m, revisit_rate=record.revisit_rate, snapshot=agent.snapshot(),
        )

    # ---- judging -------------------------------------------------------------------------------------
    def goal_reference(self, goal: GoalInstance) -> np.ndarray:
        """Where the goal instance is: its observed centroid, or the benchmark's position."""
        iid = self.goal_id(goal)
        seen = self._seen.get(iid) if iid is not None else None
        centroid = seen.centroid() if seen is not None else None
        return np.asarray(goal.position, dtype=np.float64) if centroid is None else centroid

    def goal_id(self, goal: GoalInstance) -> int | None:
        """The goal's semantic id, when its object id names one of the sensor's instances of its category."""
        iid = semantic_id(goal.object_id)
        if iid is None:
            return None
        category = self.categories.get(iid)
        if category is not None and not _same_category(category, goal.category):
            return None
        return iid

    def seen(self, goal: GoalInstance) -> _Seen | None:
        iid = self.goal_id(goal)
        if iid is None:
            return None
        found = self._seen.get(iid)
        return found if found is not None and found.first_step is not None else None

    def nearest_instance(self, point: np.ndarray) -> tuple[int, str, float] | None:
        """The seen instance whose centroid is nearest ``point`` on the floor: (id, category, metres)."""
        best: tuple[int, str, float] | None = None
        for iid, seen in self._seen.items():
            c = seen.centroid()
            if c is None or seen.first_step is None or iid not in self.categories:
                continue
            d = float(np.linalg.norm(c[[0, 2]] - point[[0, 2]]))
            if best is None or d < best[2]:
                best = (iid, self.categories[iid], d)
        return best

    def explored_share(self, occupancy: np.ndarray | None, origin_xz: tuple[float, float],
                       resolution_m: float) -> float | None:
        """Share of the true navigable floor that the agent's map has explored (None without a floor plan)."""
        if self.floor_plan is None or occupancy is None:
            return None
        navigable, (ox, oz), res = self.floor_plan
        rows, cols = np.nonzero(np.asarray(navigable))  # rows = z, cols = x
        if not len(rows):
            return None
        x = ox + (cols + 0.5) * res
        z = oz + (rows + 0.5) * res
        occ = np.asarray(occupancy)  # rows = z, cols = x; -1 unexplored
        r = np.floor((z - origin_xz[1]) / resolution_m).astype(int)
        c = np.floor((x - origin_xz[0]) / resolution_m).astype(int)
        inside = (r >= 0) & (r < occ.shape[0]) & (c >= 0) & (c < occ.shape[1])
        explored = np.zeros(len(rows), dtype=bool)
        explored[inside] = occ[r[inside], c[inside]] >= 0
        return round(float(explored.mean()), 3)


def _box_holds(box_min: np.ndarray, box_max: np.ndarray, point: np.ndarray) -> bool:
    lo, hi = box_min[[0, 2]] - MATCH_MARGIN_M, box_max[[0, 2]] + MATCH_MARGIN_M
    return bool(np.all(point[[0, 2]] >= lo) and np.all(point[[0, 2]] <= hi))


def _accepts(goal: GoalInstance, category: str) -> bool:
    return _same_category(category, goal.category) or any(_same_category(category, c) for c in goal.children_categories)


def _goal_of(evidence: FailureEvidence, subtask: Subtask, category: str, box_min: np.ndarray,
             box_max: np.ndarray) -> GoalInstance | None:
    for goal in subtask.goals:
        if _accepts(goal, category) and _box_holds(box_min, box_max, evidence.goal_reference(goal)):
            return goal
    return None


def _distance_to_goals(evidence: FailureEvidence, subtask: Subtask, point: np.ndarray) -> float | None:
    ds = [float(np.linalg.norm(evidence.goal_reference(g)[[0, 2]] - point[[0, 2]])) for g in subtask.goals]
    return round(min(ds), 2) if ds else None


def diagnose(
    evidence: FailureEvidence,
    subtask: Subtask,
    *,
    success: bool | None,
    stopped: bool,
    shortest_path_m: float | None,
    revisit_rate: float,
    snapshot: Any = None,
) -> tuple[str | None, dict[str, Any]]:
    """``(cause, detail)`` of a failed navigation subtask; ``(None, {})`` when it succeeded or has no
    navigation outcome (EQA). ``snapshot`` is the agent's map at the end (``MapSnapshot``)."""
    if success is None or success:
        return None, {}
    if not subtask.goals or not any(g.view_points for g in subtask.goals):
        return "unreachable_goal", {"reason": "no goal instance has a view point", "goals": len(subtask.goals)}
    if shortest_path_m is None or not math.isfinite(float(shortest_path_m)):
        return "unreachable_goal", {"reason": "no goal view point is reachable from the subtask's start",
                                    "goals": len(subtask.goals)}
    detail: dict[str, Any] = {"stopped": bool(stopped)}
    seen_goals = [(g, s) for g in subtask.goals if (s := evidence.seen(g)) is not None]
    detail["seen"] = bool(seen_goals) if evidence.semantic_available else None

    hits, misses = [], []
    for t in evidence.targets:
        goal = _goal_of(evidence, subtask, t.category, t.box_min, t.box_max)
        (hits if goal is not None else misses).append((t, goal))
    if hits:
        t, goal = hits[-1]
        detail.update(target={"map_id": t.map_id, "category": t.category, "step": t.step,
                              "goal_object_id": goal.object_id if goal else None},
                      gave_up=t.map_id in evidence.gave_up)
        return "recognised_not_reached", detail
    if misses:
        wrong = []
        for t, _ in misses:
            item: dict[str, Any] = {"map_id": t.map_id, "category": t.category, "step": t.step,
                                    "distance_to_goal_m": _distance_to_goals(evidence, subtask, t.centroid)}
            near = evidence.nearest_instance(t.centroid)
            if near is not None and near[2] <= MATCH_MARGIN_M + 0.5 * float(np.linalg.norm((t.box_max - t.box_min)[[0, 2]])):
                item["instance"] = {"id": near[0], "category": near[1]}
            wrong.append(item)
        detail["distractors"] = wrong
        detail["stopped_at_distractor"] = bool(stopped and not (misses[-1][0].map_id in evidence.gave_up))
        return "wrong_instance", detail
    for obj in list(getattr(snapshot, "objects", []) or []):
        lo, hi = np.minimum(obj.bbox_min, obj.bbox_max), np.maximum(obj.bbox_min, obj.bbox_max)
        goal = _goal_of(evidence, subtask, str(obj.category), lo, hi)
        if goal is not None:
            detail.update(map_id=int(obj.object_id), category=str(obj.category), goal_object_id=goal.object_id)
            return "mapped_not_recognised", detail
    if seen_goals:
        goal, s = max(seen_goals, key=lambda gs: gs[1].max_pixels)
        detail.update(goal_object_id=goal.object_id, max_pixels=int(s.max_pixels),
                      max_fraction=round(float(s.max_fraction), 4), first_step=s.first_step)
        return "seen_not_mapped", detail
    share = None
    if snapshot is not None:
        share = evidence.explored_share(snapshot.occupancy, snapshot.origin_xz, snapshot.resolution_m)
    detail.update(explored_share=share, revisit_rate=round(float(revisit_rate), 3))
    return ("stopped_early" if stopped else "budget_spent_exploring"), detail


def tally(records: list[Any]) -> dict[str, Any]:
    """``{"failed_subtasks", "overall": {cause: n}, "per_goal_type": {type: {cause: n}}}`` over the
    records that carry a cause; every cause of :data:`CAUSES` is present (0 when none)."""
    overall: Counter[str] = Counter()
    per_type: dict[str, Counter[str]] = {}
    for r in records:
        cause = getattr(r, "failure_cause", None)
        if not cause:
            continue
        overall[cause] += 1
        per_type.setdefault(str(r.goal_type), Counter())[cause] += 1
    order = list(CAUSES) + sorted(set(overall) - set(CAUSES))
    return {
        "failed_subtasks": int(sum(overall.values())),
        "overall": {c: int(overall.get(c, 0)) for c in order},
        "per_goal_type": {t: {c: int(n.get(c, 0)) for c in order} for t, n in sorted(per_type.items())},
    }


def markdown_table(counts: dict[str, Any]) -> list[str]:
    """The report's table of :func:`tally`: one row per cause, all failed subtasks and per goal type."""
    types = list(counts.get("per_goal_type", {}))
    lines = ["| cause | failed subtasks | " + " | ".join(types) + (" |" if types else ""),
             "|---|---|" + "---|" * len(types)]
    for cause, n in counts.get("overall", {}).items():
        per = [str(counts["per_goal_type"][t].get(cause, 0)) for t in types]
        lines.append(f"| {cause.replace('_', ' ')} | {n} | " + " | ".join(per) + (" |" if per else ""))
    lines += ["", (f"{counts.get('failed_subtasks', 0)} failed subtasks, one cause each: the first that holds "
                   "in the order of the table (evaluation/scoring/failure_causes.py says what each means).")]
    return lines
