"""Settings of the embedded house generator (owned by ``metanav.sim``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SimConfig:
    min_rooms: int = 4
    max_rooms: int = 12
    wall_thickness_m: float = 0.15
    wall_height_m: float = 2.6
    navmap_resolution_m: float = 0.05
