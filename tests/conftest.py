"""Shared pytest fixtures: the location of the real benchmark sample files (may be absent)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED_BENCHMARKS = Path(os.environ.get("METANAV_SHARED_BENCHMARKS", Path(__file__).resolve().parents[2] / "shared" / "benchmarks"))


@pytest.fixture(scope="session")
def shared_benchmarks() -> Path:
    """Folder with the sample of the real benchmark files; tests using it skip when it is absent."""
    if not SHARED_BENCHMARKS.is_dir():
        pytest.skip(f"real benchmark sample not found at {SHARED_BENCHMARKS}")
    return SHARED_BENCHMARKS
