"""Optional outputs (pictures, videos, plots, the run page) that may fail without stopping a run.

A run's records are what it is for; a picture is a view of them. So every optional output is drawn
through :class:`OutputGuard`, after the records it shows are on disk: an exception inside a drawer
becomes an :class:`OutputFailure` — which episode, which output, the error in one line — printed as a
warning, kept in the run folder's ``output_failures.jsonl`` (appended, like the episode log, so a
resumed or grown run keeps the failures of its earlier parts) and listed in ``summary.json`` and the
reports. ``metanav view RUN --rebuild`` redraws what can be redrawn later.
"""

from __future__ import annotations

import fcntl
import json
import os
import sys
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TextIO, TypeVar

OUTPUT_FAILURES_FILE = "output_failures.jsonl"
ERROR_CHARS = 300  # an error is one line; a hostile or huge message is cut

T = TypeVar("T")


@dataclass(frozen=True)
class OutputFailure:
    """One optional output that could not be written.

    ``output`` names it in words ("episode map", "episode video", "goal images", "run page", …);
    ``episode_index`` / ``episode_key`` say whose it was (None for the run's own outputs);
    ``error`` is the exception in one line with where it was raised (``file:line``)."""

    output: str
    error: str
    episode_index: int | None = None
    episode_key: str | None = None

    def describe(self) -> str:
        """The failure as the one line a user reads."""
        whose = f"episode {self.episode_index} ({self.episode_key}): " if self.episode_index is not None else ""
        return f"{whose}{self.output} was not written: {self.error}"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> OutputFailure:
        if not isinstance(data, dict) or not isinstance(data.get("output"), str):
            raise TypeError("an output failure must be a JSON object with an 'output' name")
        index = data.get("episode_index")
        return cls(
            output=str(data["output"]),
            error=str(data.get("error", "")),
            episode_index=int(index) if isinstance(index, int) else None,
            episode_key=str(data["episode_key"]) if data.get("episode_key") is not None else None,
        )


def one_line_error(exc: BaseException) -> str:
    """``Type: message (at file.py:line)``: the exception on one line, cut to :data:`ERROR_CHARS`."""
    message = " ".join(str(exc).split()) or "(no message)"
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    text = f"{type(exc).__name__}: {message}"
    if len(text) > ERROR_CHARS:
        text = text[: ERROR_CHARS - 1] + "…"
    return text + where


class OutputGuard:
    """Runs optional outputs for one episode (or for the run): a drawer that raises is recorded,
    warned about on ``stream`` in one line, and the caller goes on."""

    def __init__(
        self, episode_index: int | None = None, episode_key: str | None = None, stream: TextIO | None = None
    ) -> None:
        self.episode_index = episode_index
        self.episode_key = episode_key
        self.stream = stream
        self.failures: list[OutputFailure] = []

    def attempt(self, output: str, draw: Callable[..., T], *args: Any, **kwargs: Any) -> T | None:
        """``draw(*args, **kwargs)``, or None when it raised (an ``Exception``: Ctrl-C still stops)."""
        try:
            return draw(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - any drawer failure is recorded, never fatal
            failure = OutputFailure(output, one_line_error(exc), self.episode_index, self.episode_key)
            self.failures.append(failure)
            print(f"metanav: warning: {failure.describe()}", file=self.stream or sys.stderr, flush=True)
            return None


def append_failures(out_dir: Path, failures: Iterable[OutputFailure]) -> None:
    """Append ``failures`` to the run folder's log in one locked write (workers write side by side)."""
    text = "".join(json.dumps(f.to_dict(), separators=(",", ":")) + "\n" for f in failures)
    if not text:
        return
    with open(Path(out_dir) / OUTPUT_FAILURES_FILE, "a", encoding="utf-8") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def read_failures(out_dir: Path) -> list[OutputFailure]:
    """Every readable failure in the run folder's log (a torn or bad line is skipped: the log only
    explains missing pictures, it is never a reason to refuse a run)."""
    path = Path(out_dir) / OUTPUT_FAILURES_FILE
    if not path.is_file():
        return []
    failures: list[OutputFailure] = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        try:
            failures.append(OutputFailure.from_dict(json.loads(line)))
        except (ValueError, TypeError):
            continue
    return failures


def failure_dicts(failures: Sequence[OutputFailure]) -> list[dict[str, Any]]:
    """The failures as ``summary.json`` lists them, in episode order (the run's own outputs last)."""
    ordered = sorted(failures, key=lambda f: (f.episode_index is None, f.episode_index or 0, f.output))
    return [f.to_dict() for f in ordered]


def failures_of(summary: dict[str, Any]) -> list[OutputFailure]:
    """The failed outputs a summary lists (``output_failures``); an unreadable entry is skipped."""
    failures = []
    for item in summary.get("output_failures") or []:
        try:
            failures.append(OutputFailure.from_dict(item))
        except TypeError:
            continue
    return failures


def failure_lines(summary: dict[str, Any]) -> list[str]:
    """One line per failed output a summary lists, for the reports."""
    return [f.describe() for f in failures_of(summary)]
