"""Settings of D1 spatial memory (owned by ``metanav.mapping``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class MappingConfig:
    voxel_size_m: float = 0.1
    truncation_m: float = 0.3
    max_depth_m: float = 5.0
