"""Shared pytest fixtures: the location of the real benchmark sample files (may be absent); the tests
folder on ``sys.path`` for helpers shared by several test files."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

_TESTS = str(Path(__file__).resolve().parent)
if _TESTS not in sys.path:  # shared test helpers (import_walk) import by name
    sys.path.insert(0, _TESTS)

SHARED_BENCHMARKS = Path(os.environ.get("METANAV_SHARED_BENCHMARKS", Path(__file__).resolve().parents[2] / "shared" / "benchmarks"))


@pytest.fixture(scope="session")
def shared_benchmarks() -> Path:
    """Folder with the sample of the real benchmark files; tests using it skip when it is absent."""
    if not SHARED_BENCHMARKS.is_dir():
        pytest.skip(f"real benchmark sample not found at {SHARED_BENCHMARKS}")
    return SHARED_BENCHMARKS
