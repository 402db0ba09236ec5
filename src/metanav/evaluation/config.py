"""Settings of the evaluation harness (owned by ``metanav.evaluation``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class EvalConfig:
    benchmark: str = "goat"
    episodes: int = 10
    seed: int = 0
    workers: int = 1
    executor: str = "local"
    success_radius_m: float = 1.0
