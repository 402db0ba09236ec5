"""Explicit rules over the episodic memory: the offline reflection and summary (and the LLM fallbacks).

Reflection (paper §3.4: Avoid / Try / Evidence) from three observations a person would make when the
robot stalls:

1. **revisited places** — recent positions clustered within ``reflection_visit_radius_m``; a cluster
   with ``reflection_min_visits`` or more visits is a region to *avoid* (x, z, radius);
2. **frontiers chased without gain** — a frontier chosen twice or more in the short-term buffer while
   the exploration gain stayed low is to *avoid* too;
3. **where to go instead** — *try* the open frontiers outside those regions that are large (a big
   opening hides more unexplored space) and far from the stuck area ("the opposite direction").

The result carries both the text (for prompts) and the structure (``avoid_regions``,
``try_frontier_ids``), which the offline scorer honours.

**Dead ends in the episodic memory.** The offline backend reads B_st and S_lt the way an LLM reads
them in its prompt: a frontier target is *tried without gain* when B_st shows a planning cycle that
reached it (the next cycle started within :data:`REACHED_M` of it) or chose it twice, and the new
space those cycles uncovered stayed below :data:`LOW_GAIN_M3` (:func:`buffer_dead_ends`). The summary
keeps those places as a "tried without gain:" list that survives every compression
(:func:`rule_summary`, :func:`summary_dead_ends`), so they stay avoided after they leave the
K-window. Without summaries ("w/o long-term summary") only the K newest cycles are remembered;
without episodic memory nothing is.
"""

from __future__ import annotations

import math
import re
from collections import Counter

import numpy as np

from metanav.reasoning.base import ReflectionRequest, SummaryRequest
from metanav.reasoning.templates import _direction, _xz, visit_counts
from metanav.types import EpisodicEntry, FrontierRegion, Reflection

RECENT_POSITIONS = 15  # positions looked at for "stuck around here" (≈ 5 replanning cycles)
MAX_SUMMARY_LINES = 8  # the long-term summary stays bounded: older segments are merged
LOW_GAIN_M3 = 0.5  # a chosen frontier "paid off" when the buffer's gain while chasing it exceeds this
REACHED_M = 1.0  # a cycle reached its frontier target when the next cycle started this close to it (m)
MAX_DEAD_ENDS = 8  # places the summary keeps as "tried without gain" (the newest)
DEAD_END_MARK = "tried without gain:"
_TARGET = re.compile(r"frontier (\d+) at \((-?\d+(?:\.\d+)?), (-?\d+(?:\.\d+)?)\)")
_PLACE = re.compile(r"\((-?\d+(?:\.\d+)?), (-?\d+(?:\.\d+)?)\)")


def _in_region(p: np.ndarray, regions: list[tuple[float, float, float]]) -> bool:
    return any(np.hypot(p[0] - x, p[2] - z) <= r for x, z, r in regions)


def buffer_dead_ends(entries: list[EpisodicEntry]) -> list[tuple[float, float]]:
    """(x, z) of the frontier targets B_st shows as tried without gain (module docstring).

    The target is read from the cycle's action text ("go to frontier 14 at (8.4, -1.2)"), as a model
    reading the prompt would; cycles toward another kind of waypoint do not count.
    """
    tried: dict[tuple[float, float], list[float]] = {}  # target -> [cycles, gain, reached]
    for i, e in enumerate(entries):
        m = _TARGET.search(e.action)
        if m is None:
            continue
        target = (float(m.group(2)), float(m.group(3)))
        key = next((k for k in tried if math.hypot(k[0] - target[0], k[1] - target[1]) <= REACHED_M), target)
        item = tried.setdefault(key, [0.0, 0.0, 0.0])
        item[0] += 1
        item[1] += float(e.unknown_gain or 0.0)
        if i + 1 < len(entries):
            nxt = np.asarray(entries[i + 1].position, dtype=np.float64)
            if math.hypot(float(nxt[0]) - target[0], float(nxt[2]) - target[1]) <= REACHED_M:
                item[2] = 1.0
    return [k for k, (cycles, gain, reached) in tried.items() if (reached or cycles >= 2) and gain < LOW_GAIN_M3]


def summary_dead_ends(summary: str) -> list[tuple[float, float]]:
    """(x, z) of the places S_lt lists after "tried without gain:" (any line, newest last)."""
    places: list[tuple[float, float]] = []
    for line in (summary or "").splitlines():
        _, mark, rest = line.partition(DEAD_END_MARK)
        if mark:
            places += [(float(x), float(z)) for x, z in _PLACE.findall(rest)]
    return places


def memory_dead_ends(short_term: list[EpisodicEntry], long_term: str) -> list[tuple[float, float]]:
    """Everything the episodic memory records as tried without gain: S_lt's list, then B_st's."""
    return summary_dead_ends(long_term) + buffer_dead_ends(short_term)


def _dead_end_text(places: list[tuple[float, float]]) -> str:
    return f"{DEAD_END_MARK} " + ", ".join(f"({x:.1f}, {z:.1f})" for x, z in places[-MAX_DEAD_ENDS:])


def rule_reflection(
    req: ReflectionRequest, visit_radius_m: float = 1.5, min_visits: int = 3, max_try: int = 2
) -> Reflection:
    """Avoid / Try / Evidence from the request's history (see the module docstring)."""
    recent = list(req.visited[-RECENT_POSITIONS:]) or [e.position for e in req.short_term]
    clusters = [(c, n) for c, n in visit_counts(recent, visit_radius_m) if n >= min_visits][:2]
    avoid: list[str] = []
    regions: list[tuple[float, float, float]] = []
    for centre, n in clusters:
        regions.append((float(centre[0]), float(centre[2]), float(visit_radius_m)))
        avoid.append(f"the region around {_xz(centre)}, visited {n} times in the last {len(recent)} steps without new space")

    chosen = Counter(e.frontier_id for e in req.short_term if e.frontier_id is not None)
    gains: dict[int, float] = {}
    for e in req.short_term:
        if e.frontier_id is not None and e.unknown_gain is not None:
            gains[e.frontier_id] = gains.get(e.frontier_id, 0.0) + float(e.unknown_gain)
    by_id = {int(f.region_id): f for f in req.frontiers}
    stale: list[int] = []
    for fid, count in sorted(chosen.items()):
        if count >= 2 and gains.get(fid, 0.0) < LOW_GAIN_M3:
            stale.append(int(fid))
            avoid.append(f"frontier {fid}: chosen {count} times, uncovered only {gains.get(fid, 0.0):.2f} m³")
            if fid in by_id:
                c = by_id[fid].centroid
                regions.append((float(c[0]), float(c[2]), 1.0))

    remembered = [p for p in memory_dead_ends(req.short_term, req.long_term_summary)
                  if not _in_region(np.array([p[0], 0.0, p[1]]), regions)][-MAX_DEAD_ENDS:]
    for x, z in remembered:
        regions.append((x, z, REACHED_M))
        avoid.append(f"({x:.1f}, {z:.1f}): the episodic memory records it as tried without gain")

    stuck = clusters[0][0] if clusters else req.agent_position
    attempt, try_ids = _try_frontiers(req.frontiers, regions, stale, stuck, max_try)

    parts = []
    if req.recent_gains:
        g = np.asarray(req.recent_gains, dtype=np.float64)
        parts.append(f"exploration gain averaged {float(g.mean()):.2f} m³/step over the last {len(g)} steps")
    if clusters:
        parts.append(f"{clusters[0][1]} of the last {len(recent)} positions lie within {visit_radius_m:.1f} m of {_xz(stuck)}")
    if stale:
        parts.append("frontiers " + ", ".join(map(str, stale)) + " were pursued repeatedly without payoff")
    if remembered:
        parts.append(f"the episodic memory lists {len(remembered)} place(s) already tried without gain")
    if not parts:
        parts.append("no progress in the recent steps, but no single revisited place or frontier explains it")
    return Reflection(
        avoid=avoid,
        try_next=attempt,
        evidence="; ".join(parts) + ".",
        avoid_regions=regions,
        try_frontier_ids=try_ids,
        step=req.step,
    )


def _try_frontiers(
    frontiers: list[FrontierRegion],
    regions: list[tuple[float, float, float]],
    stale: list[int],
    stuck: np.ndarray,
    max_try: int,
) -> tuple[list[str], list[int]]:
    if not frontiers:
        return ["turn around and re-scan for openings the map has not marked yet"], []
    outside = [f for f in frontiers if not _in_region(f.centroid, regions) and int(f.region_id) not in stale]
    pool = outside or list(frontiers)
    sizes = np.array([max(f.size_m2, f.num_voxels * 0.01) for f in pool])
    dists = np.array([float(np.hypot(*(f.centroid - stuck)[[0, 2]])) for f in pool])
    value = 0.5 * sizes / max(float(sizes.max()), 1e-9) + 0.5 * dists / max(float(dists.max()), 1e-9)
    order = sorted(range(len(pool)), key=lambda i: (-value[i], int(pool[i].region_id)))[:max_try]
    texts, ids = [], []
    for i in order:
        f = pool[i]
        where = _direction(stuck, f.centroid)
        note = "" if outside else " (no frontier lies outside the revisited area)"
        texts.append(
            f"frontier {f.region_id}: a {f.size_m2:.1f} m² unexplored opening {dists[i]:.1f} m from the stuck area, "
            f"to the {where}{note}"
        )
        ids.append(int(f.region_id))
    return texts, ids


def rule_summary(req: SummaryRequest) -> str:
    """Previous summary + one line for this buffer (steps, path, frontiers, gain), bounded in length."""
    lines = [ln for ln in (req.previous_summary or "").splitlines() if ln.strip()]
    if req.entries:
        e0, e1 = req.entries[0], req.entries[-1]
        pts = np.stack([np.asarray(e.position, dtype=np.float64) for e in req.entries])
        travelled = float(np.linalg.norm(np.diff(pts[:, [0, 2]], axis=0), axis=1).sum()) if len(pts) > 1 else 0.0
        chosen = Counter(e.frontier_id for e in req.entries if e.frontier_id is not None)
        tried = ", ".join(f"{k}" + (f" ({v}x)" if v > 1 else "") for k, v in sorted(chosen.items())) or "none"
        gains = [float(e.unknown_gain) for e in req.entries if e.unknown_gain is not None]
        gain = f"{sum(gains):.1f} m³ of new space" if gains else "gain unknown"
        lo, hi = pts[:, [0, 2]].min(axis=0), pts[:, [0, 2]].max(axis=0)
        verdict = "little progress" if gains and sum(gains) < LOW_GAIN_M3 * len(gains) else "progress"
        ends = buffer_dead_ends(list(req.entries))
        lines.append(
            f"Steps {e0.step}-{e1.step}: {_xz(e0.position)} -> {_xz(e1.position)}, {travelled:.1f} m within "
            f"x {lo[0]:.1f}..{hi[0]:.1f}, z {lo[1]:.1f}..{hi[1]:.1f}; frontiers tried: {tried}; {gain} ({verdict})"
            + (f"; {_dead_end_text(ends)}." if ends else ".")
        )
    if len(lines) > MAX_SUMMARY_LINES:
        merged = lines[: len(lines) - MAX_SUMMARY_LINES + 1]
        count = 0
        for line in merged:
            m = re.match(r"Earlier: (\d+) segments", line)
            count += int(m.group(1)) if m else 1
        ends = summary_dead_ends("\n".join(merged))  # dead ends survive the compression
        earlier = f"Earlier: {count} segments explored (details compressed)" + (f"; {_dead_end_text(ends)}." if ends else ".")
        lines = [earlier] + lines[len(merged) :]
    return "\n".join(lines)
