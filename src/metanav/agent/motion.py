"""Blocked-move detection from the agent's own pose (it never sees the environment's step result).

A move is *blocked* when the agent ended far from the waypoint it commanded: it did not move, or the
world sent it elsewhere (the agent's map showed a way the real world lacks). ``BLOCKED_LIMIT`` in a
row make the current waypoint unreachable for a while; the agent decides what that means for the
phase it is in.
"""

from __future__ import annotations

import numpy as np

from metanav.agent.geometry import floor_distance
from metanav.types import Action, ActionKind

BLOCKED_LIMIT = 2  # consecutive blocked moves before the waypoint counts as unreachable


class MotionMonitor:
    """The last commanded move and how many moves in a row ended far from their waypoint."""

    def __init__(self, max_step_m: float) -> None:
        self._max_step_m = float(max_step_m)
        self.blocked_total = 0  # per episode (a diagnostic)
        self.reset_subtask()

    def reset_episode(self) -> None:
        self.blocked_total = 0

    def reset_subtask(self) -> None:
        self._last_move: tuple[np.ndarray, np.ndarray] | None = None  # (from, commanded target)
        self._blocked_run = 0

    def remember(self, position: np.ndarray, action: Action) -> bool:
        """Note the action just decided at ``position``; True when it is a move toward a target."""
        if action.kind == ActionKind.MOVE and action.target is not None:
            self._last_move = (position.copy(), np.asarray(action.target, dtype=np.float64).copy())
            return True
        self._last_move = None
        return False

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
        else:
            self._blocked_run = 0
        if self._blocked_run >= BLOCKED_LIMIT:
            self._blocked_run = 0
            return True
        return False
