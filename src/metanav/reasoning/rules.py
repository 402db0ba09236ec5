"""Explicit rules over the episodic memory that both backends use: the rule summary and the places
the memory records as tried without gain.

:func:`rule_summary` is the offline backend's summary and the OpenAI backend's fallback when the
model gives no usable one, so it lives with the interface rather than in either implementation. The
offline reflection rule, which only the stand-in uses, is :mod:`metanav.reasoning.offline.reflection`.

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

from metanav.reasoning.base import SummaryRequest
from metanav.reasoning.templates import _xz
from metanav.types import EpisodicEntry

MAX_SUMMARY_LINES = 8  # the long-term summary stays bounded: older segments are merged
LOW_GAIN_M3 = 0.5  # a chosen frontier "paid off" when the buffer's gain while chasing it exceeds this
REACHED_M = 1.0  # a cycle reached its frontier target when the next cycle started this close to it (m)
MAX_DEAD_ENDS = 8  # places the summary keeps as "tried without gain" (the newest)
DEAD_END_MARK = "tried without gain:"
_TARGET = re.compile(r"frontier (\d+) at \((-?\d+(?:\.\d+)?), (-?\d+(?:\.\d+)?)\)")
_PLACE = re.compile(r"\((-?\d+(?:\.\d+)?), (-?\d+(?:\.\d+)?)\)")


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
