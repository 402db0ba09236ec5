"""Settings of D3 reflection and correction (owned by ``metanav.reflection``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ReflectionConfig:
    buffer_size: int = 5  # K (paper: 5)
    epsilon_gain_m3: float = 0.5
    n_stag: int = 3
    t_cool: int = 5
