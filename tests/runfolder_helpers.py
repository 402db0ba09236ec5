"""Helpers of the tests that check run folders and the command line on the fake world: quiet
settings, a folder's fingerprint, the one error line, a finished run, and the command line switched
to the fake world.

Importable by name from any test: tests/conftest.py puts this folder on ``sys.path`` (and the
conftest files of tests/cli and tests/evaluation put ``evalfakes`` there).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import evalfakes as F
import pytest

from metanav.config import load_config
from metanav.evaluation.run import harness
from metanav.evaluation.run.harness import run_evaluation
from metanav.types import Episode

QUIET = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20"]


def md5s(folder: Path) -> dict[str, str]:
    """md5 of every file under ``folder`` (relative path -> digest); the folder's whole content."""
    return {
        str(p.relative_to(folder)): hashlib.md5(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*")) if p.is_file()
    }


def one_line_error(err: str) -> str:
    """The only non-empty line of ``err`` (asserts there is exactly one, and no traceback)."""
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def use_fake_stack(monkeypatch: pytest.MonkeyPatch) -> list[Episode]:
    """Make the command line run the fake world: three fake episodes and the stand-in agent."""
    episodes = F.make_goat_episodes(3)
    monkeypatch.setattr(harness, "load_episodes", lambda config: episodes[: int(config.eval.episodes)])
    monkeypatch.setattr(harness, "DefaultFactory", F.FakeFactory)
    return episodes


def finished_run(out: Path, *overrides: str, n: int = 2) -> None:
    """A finished quiet run of ``n`` fake episodes in ``out``."""
    config = load_config("fast", "metanav", [*QUIET, f"eval.episodes={n}", *overrides])
    run_evaluation(config, out, episodes=F.make_goat_episodes(n), factory=F.FakeFactory())
