"""Puts tests/evaluation on sys.path so the harness fakes (evalfakes) import by name in workers too."""

from __future__ import annotations

import sys
from pathlib import Path

_FAKES = str(Path(__file__).resolve().parents[1] / "evaluation")
if _FAKES not in sys.path:
    sys.path.insert(0, _FAKES)
