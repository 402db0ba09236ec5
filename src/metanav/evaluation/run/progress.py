"""The progress bar of a run: episodes done, running success rate and model calls made (tqdm)."""

from __future__ import annotations

import sys
from collections.abc import Iterable

from tqdm import tqdm

from metanav.evaluation.records import SubtaskRecord


class Progress:
    """A tqdm bar over episodes; its postfix shows running SR (navigation subtasks) and calls."""

    def __init__(self, total: int, already: Iterable[list[SubtaskRecord]], enabled: bool = True) -> None:
        self.successes = 0
        self.judged = 0
        self.calls = 0
        self.match_sum = 0.0
        self.matched = 0
        done = 0
        for recs in already:
            self._count(recs)
            done += 1
        self.bar = tqdm(
            total=total, initial=done, desc="episodes", unit="ep", disable=not enabled, file=sys.stderr,
            dynamic_ncols=True,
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

    def _postfix(self) -> None:
        info: dict[str, str] = {}
        if self.judged:
            info["SR"] = f"{100.0 * self.successes / self.judged:.1f}%"
        if self.matched:
            info["LLM-Match"] = f"{self.match_sum / self.matched:.1f}"
        info["calls"] = str(self.calls)
        self.bar.set_postfix(info, refresh=True)

    def update(self, records: list[SubtaskRecord]) -> None:
        self._count(records)
        self.bar.update(1)
        self._postfix()

    def close(self) -> None:
        self.bar.close()
