"""Blocked-move detection from the agent's own pose (it never sees the environment's step result).

A move is *blocked* when the agent ended far from the waypoint it commanded: it did not move, or the
world sent it elsewhere (the agent's map showed a way the real world lacks). ``BLOCKED_LIMIT`` in a
row make the current waypoint unreachable for a while; the agent decides what that means for the
phase it is in.

A blocked move that ended *on* the commanded polyline, short of its end, ran into something its map
did not show (``env.motion=agent-path`` stops at the first collision): the point just ahead along the
polyline is remembered as a *bump* and made non-navigable in every later map of the episode
(:meth:`MotionMonitor.apply_bumps`), as a robot's bumper or costmap would — otherwise every plan from
there leaves through the same gap the world lacks and the agent stands still for the rest of the
episode (dev seed 1000, episode 0: 60 steps at one spot).

Bumps are guesses and can wall the agent in (report seed 5000, episode 0: after two blocked moves
no frontier was reachable again and all ten subtasks ended after 3 steps). So, like a navigation
stack's "clear costmap" recovery, the explorer forgets them (:meth:`MotionMonitor.forget_bumps`)
when no frontier is reachable, before it counts that step toward giving up.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from metanav.agent.geometry import floor_distance
from metanav.types import Action, ActionKind

BLOCKED_LIMIT = 2  # consecutive blocked moves before the waypoint counts as unreachable
BUMP_AHEAD_M = 0.12  # the obstacle is taken to lie this far ahead of where a blocked move stopped
BUMP_RADIUS_M = 0.15  # map cells within this of a bump stop being navigable
ON_PLAN_M = 0.1  # a stop this close to the commanded polyline counts as "stopped on the plan"
MAX_BUMPS = 400  # per episode (oldest dropped)
STOREY_M = 0.5  # bumps from another floor height are not applied


class MotionMonitor:
    """The last commanded move and how many moves in a row ended far from their waypoint."""

    def __init__(self, max_step_m: float) -> None:
        self._max_step_m = float(max_step_m)
        self.blocked_total = 0  # per episode (a diagnostic)
        self.bumps: list[np.ndarray] = []  # per episode: floor points where a move ran into something
        self.reset_subtask()

    def reset_episode(self) -> None:
        self.blocked_total = 0
        self.bumps = []

    def reset_subtask(self) -> None:
        self._last_move: tuple[np.ndarray, np.ndarray] | None = None  # (from, commanded target)
        self._last_plan: list[np.ndarray] = []  # the commanded polyline, from the start position
        self._blocked_run = 0

    def remember(self, position: np.ndarray, action: Action) -> bool:
        """Note the action just decided at ``position``; True when it is a move toward a target."""
        if action.kind == ActionKind.MOVE and action.target is not None:
            self._last_move = (position.copy(), np.asarray(action.target, dtype=np.float64).copy())
            plan = action.path if action.path else [action.target]
            self._last_plan = [position.copy()] + [np.asarray(p, dtype=np.float64).copy() for p in plan]
            return True
        self._last_move = None
        self._last_plan = []
        return False

    def apply_bumps(self, navmap: Any, height_m: float) -> None:
        """Make the remembered bumps of this floor non-navigable on a freshly built map."""
        here = [b for b in self.bumps if abs(float(b[1]) - height_m) < STOREY_M]
        if here and hasattr(navmap, "block"):
            navmap.block(np.array(here), BUMP_RADIUS_M)

    def forget_bumps(self) -> int:
        """Drop every remembered bump (the recovery above); returns how many there were."""
        count = len(self.bumps)
        self.bumps = []
        return count

    def _note_bump(self, position: np.ndarray) -> None:
        """A blocked move that stopped on its polyline: remember the point just ahead along it."""
        pts = self._last_plan
        best: tuple[float, np.ndarray] | None = None
        for a, b in itertools.pairwise(pts):
            ab = (b - a)[[0, 2]]
            length = float(np.linalg.norm(ab))
            if length < 1e-6:
                continue
            u = float(np.clip(np.dot((position - a)[[0, 2]], ab) / length**2, 0.0, 1.0))
            off = float(np.linalg.norm((a + (b - a) * u - position)[[0, 2]]))
            if best is None or off < best[0]:
                best = (off, ab / length)
        if best is None or best[0] > ON_PLAN_M:
            return  # deflected elsewhere (the world's own shortest path): no obstacle ahead on the plan
        bump = position.copy()
        bump[[0, 2]] += BUMP_AHEAD_M * best[1]
        self.bumps = (self.bumps + [bump])[-MAX_BUMPS:]

    def blocked_limit_reached(self, position: np.ndarray) -> bool:
        """Judge the last move from where the agent now is; True at the BLOCKED_LIMIT-th blocked move."""
        if self._last_move is None:
            return False
        start, target = self._last_move
        wanted = min(floor_distance(start, target), self._max_step_m)
        missed = floor_distance(position, target)
        if wanted > 0.2 and missed > max(0.25, 0.5 * wanted):
            self._blocked_run += 1
            self.blocked_total += 1
            self._note_bump(position)
        else:
            self._blocked_run = 0
        if self._blocked_run >= BLOCKED_LIMIT:
            self._blocked_run = 0
            return True
        return False
