"""``generate_house``: the passes of a house in order (layout, doors, walls, furnishing, passability).

The random passes draw from one ``numpy`` generator seeded by the house seed, so a seed and a config
always give the same house; the order of the passes is the order of the draws, and changing it
changes every house.
"""

from __future__ import annotations

import numpy as np

from metanav.sim.config import SimConfig
from metanav.sim.house.furnishing import furnish
from metanav.sim.house.layout import lay_out_rooms
from metanav.sim.house.model import House
from metanav.sim.house.openings import build_walls, place_doors
from metanav.sim.house.passability import ensure_passable
from metanav.sim.vocabulary import load_vocabulary


def generate_house(seed: int, config: SimConfig | None = None) -> House:
    """The house of a seed: identical for identical (seed, config), different across seeds."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"house seed must be a non-negative integer, got {seed!r}")
    cfg = config if config is not None else SimConfig()
    vocab = load_vocabulary()
    rng = np.random.default_rng([int(seed), 0x4855])
    rooms = lay_out_rooms(rng, cfg, vocab)
    doors = place_doors(rng, cfg, rooms)
    walls = build_walls(cfg, rooms, doors)
    objects = furnish(rng, cfg, vocab, rooms, doors)
    objects = ensure_passable(cfg, vocab, rooms, doors, walls, objects)
    return House(int(seed), cfg, rooms, doors, walls, objects, vocab)
