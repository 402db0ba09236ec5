"""Caps on model wall time: per logical call (retries and re-asks included) and per episode.

The per-request ``timeout_s`` bounds one HTTP request; these bound what a slow or flaky endpoint
can cost in total. A call gets a deadline ``min(call_s, episode time left)`` from its start; each
request's timeout is cut to the time left, and no retry or re-ask starts after the deadline. Once an
episode has spent ``episode_s`` seconds of model time, its further calls fall back without a
request. Episodes are told apart by the ``episode_id`` of the requests' instruction: the backend
sees a new id and starts that episode's account from zero. ``0`` disables a cap.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

from metanav.reasoning.base import BudgetExhausted


class ModelTimeBudget:
    """Per-call deadlines and per-episode accounts of model wall time, in seconds."""

    def __init__(self, call_s: float, episode_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        if call_s < 0 or episode_s < 0:
            raise ValueError(f"model time caps must be >= 0 s, got call {call_s}, episode {episode_s}")
        self.call_s = float(call_s)
        self.episode_s = float(episode_s)
        self.clock = clock
        self._lock = threading.Lock()
        self._episode: str | None = None
        self._spent_s = 0.0

    def _switch(self, episode: str | None) -> None:
        if episode is not None and episode != self._episode:
            self._episode, self._spent_s = episode, 0.0

    def deadline(self, episode: str | None) -> float:
        """The clock time by which a call starting now must end (``inf`` without caps).

        Raises :class:`BudgetExhausted` when ``episode`` has no model time left.
        """
        now = self.clock()
        with self._lock:
            self._switch(episode)
            limit = self.call_s if self.call_s > 0 else math.inf
            if self.episode_s > 0 and episode is not None:
                left = self.episode_s - self._spent_s
                if left <= 0:
                    raise BudgetExhausted(
                        f"episode model-time budget of {self.episode_s:g} s spent (reasoning.episode_budget_s)"
                    )
                limit = min(limit, left)
        return now + limit

    def spend(self, episode: str | None, seconds: float) -> None:
        """Charge ``seconds`` of model wall time to ``episode`` (None: evaluation-side, not charged)."""
        with self._lock:
            self._switch(episode)
            if episode is not None:
                self._spent_s += max(0.0, float(seconds))

    def spent_s(self, episode: str) -> float:
        with self._lock:
            return self._spent_s if episode == self._episode else 0.0
