"""Settings of D2 history-aware planning (owned by ``metanav.planning``).

α, β, γ, λ, σ are not given by the paper; the defaults are DESIGN.md §1's starting points.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PlannerConfig:
    alpha: float = 1.0
    beta: float = 0.3
    gamma: float = 0.5
    decay_lambda: float = 0.95
    sigma_m: float = 1.0
    replan_interval: int = 3  # N_replan (paper: 3)
