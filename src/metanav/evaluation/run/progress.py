"""The progress of a run: episodes done, running success rate and model calls made.

On a terminal it is a tqdm bar. When stderr is not a terminal (a log file, ``nohup``, a CI job)
tqdm's carriage-return redraws would pile up in the file, so the same numbers are printed as plain
lines at a bounded rate instead: one every :data:`LINE_EVERY_EPISODES`-th of the run or every
:data:`LINE_EVERY_S` seconds, whichever comes first, and one at the end.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable
from typing import TextIO

from tqdm import tqdm

from metanav.evaluation.records import SubtaskRecord

# plain-line mode: a line after each tenth of the run, or after this many seconds, and at the end
LINE_EVERY_EPISODES = 10
LINE_EVERY_S = 30.0


class Progress:
    """Running SR (navigation subtasks), LLM-Match and calls over episodes, shown as a tqdm bar on
    a terminal and as plain lines elsewhere (see the module docstring)."""

    def __init__(self, total: int, already: Iterable[list[SubtaskRecord]], enabled: bool = True,
                 stream: TextIO | None = None) -> None:
        self.successes = 0
        self.judged = 0
        self.calls = 0
        self.match_sum = 0.0
        self.matched = 0
        self.done = 0
        for recs in already:
            self._count(recs)
            self.done += 1
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        is_terminal = bool(getattr(self.stream, "isatty", lambda: False)())
        self.lines = enabled and not is_terminal
        self.every = max(1, total // LINE_EVERY_EPISODES)
        self.last_line = (self.done, time.monotonic())
        self.bar = tqdm(
            total=total, initial=self.done, desc="episodes", unit="ep", disable=not enabled or self.lines,
            file=self.stream, dynamic_ncols=True,
        )
        self._postfix()

    def _count(self, records: list[SubtaskRecord]) -> None:
        for r in records:
            if r.success is not None:
                self.judged += 1
                self.successes += int(bool(r.success))
            if r.llm_match is not None:
                self.matched += 1
                self.match_sum += r.llm_match
            self.calls += sum(r.calls.values())

    def _info(self) -> dict[str, str]:
        info: dict[str, str] = {}
        if self.judged:
            info["SR"] = f"{100.0 * self.successes / self.judged:.1f}%"
        if self.matched:
            info["LLM-Match"] = f"{self.match_sum / self.matched:.1f}"
        info["calls"] = str(self.calls)
        return info

    def _postfix(self) -> None:
        self.bar.set_postfix(self._info(), refresh=True)

    def _print_line(self) -> None:
        """One plain line: ``episodes 3/30, SR=50.0%, calls=120``."""
        shown = ", ".join(f"{k}={v}" for k, v in self._info().items())
        print(f"episodes {self.done}/{self.total}, {shown}", file=self.stream, flush=True)
        self.last_line = (self.done, time.monotonic())

    def update(self, records: list[SubtaskRecord]) -> None:
        self._count(records)
        self.done += 1
        self.bar.update(1)
        self._postfix()
        if self.lines:
            done_then, at = self.last_line
            if self.done - done_then >= self.every or time.monotonic() - at >= LINE_EVERY_S:
                self._print_line()

    def close(self) -> None:
        self.bar.close()
        if self.lines and self.done != self.last_line[0]:
            self._print_line()
