"""Circuit breaker: after N consecutive failed requests, stop asking a dead endpoint for a while.

Without it every call against a dead or overloaded server spends its full retry schedule (~12 s with
the default backoff) before falling back, so a 10-episode run against a dead port takes hours.
With it the first call that hits N consecutive failures (connection refused, time-outs, 5xx,
server-side garbage) opens the circuit; for ``cooldown_s`` seconds every request fails at once
without being sent, and the agent carries on with each call's documented fallback. After the
cool-down one trial request is let through (half-open): an answer closes the circuit, another
failure opens it for a further cool-down. Each opening and closing is recorded in ``events``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class CircuitBreaker:
    """Counts consecutive request failures; ``allow()`` says whether a request may be sent now."""

    def __init__(self, failures: int, cooldown_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        if failures < 0 or cooldown_s < 0:
            raise ValueError(f"breaker failures and cool-down must be >= 0, got {failures}, {cooldown_s}")
        self.threshold = int(failures)  # 0 = never open
        self.cooldown_s = float(cooldown_s)
        self._clock = clock
        self._lock = threading.Lock()
        self._consecutive = 0
        self._open_until: float | None = None
        self.events: list[str] = []  # "opened after 3 consecutive failures (last: …); cool-down 30 s", "closed …"
        self.opened = 0  # times the circuit opened
        self.refused = 0  # requests refused while open
        self.last_reason = ""  # the failure that last opened the circuit

    @property
    def is_open(self) -> bool:
        with self._lock:
            return self._open_until is not None and self._clock() < self._open_until

    def allow(self) -> bool:
        """True when a request may be sent: closed, or the cool-down is over (a half-open trial)."""
        with self._lock:
            if self._open_until is None or self._clock() >= self._open_until:
                return True
            self.refused += 1
            return False

    def seconds_left(self) -> float:
        """Cool-down left (s); 0 when closed."""
        with self._lock:
            if self._open_until is None:
                return 0.0
            return max(0.0, self._open_until - self._clock())

    def success(self) -> None:
        """The server answered (any answer: a completion, a 4xx, a 429)."""
        with self._lock:
            if self._open_until is not None:
                self.events.append("circuit closed: the endpoint answered after a cool-down")
            self._consecutive = 0
            self._open_until = None

    def failure(self, reason: str) -> bool:
        """A request failed on the server's side; returns True when this failure opened the circuit."""
        with self._lock:
            self._consecutive += 1
            half_open_trial = self._open_until is not None
            if self.threshold <= 0 or (self._consecutive < self.threshold and not half_open_trial):
                return False
            self._open_until = self._clock() + self.cooldown_s
            self.opened += 1
            self.last_reason = reason
            self.events.append(
                f"circuit opened after {self._consecutive} consecutive failed requests (last: {reason}); "
                f"requests fail fast for {self.cooldown_s:g} s"
            )
            return True
