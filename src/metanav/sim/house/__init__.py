"""Procedural, seeded one-floor houses: rooms joined by doors and hallways, walls, furniture.

``generate_house`` (:mod:`~metanav.sim.house.generate`) builds a house in four passes, each drawing from
one ``numpy`` generator seeded by the house seed (so a seed always gives the same house), each in a
module of its own:

1. **Layout** (:mod:`~metanav.sim.house.layout`) — a hallway spine (plus a perpendicular branch in larger
   houses) with main rooms packed along both sides, and small side rooms (closets, en-suite bathrooms)
   attached to main rooms so they are reached only through them (dead ends whose contents are only
   visible from inside).
2. **Doors and walls** (:mod:`~metanav.sim.house.openings`) — a door on every room/hallway boundary,
   extra doors between neighbouring rooms (loops), some narrow; every rectangle edge becomes a wall of
   the configured thickness, collinear edges are merged and door openings cut out (with a lintel above
   each door).
3. **Objects** (:mod:`~metanav.sim.house.furnishing`) — per room, categories drawn from the vocabulary's
   room priors (occasionally one that breaks them), placed against walls, free-standing, mounted on
   walls or on top of supports, with companions (chairs around a table, nightstands beside a bed).
   Every instance has a colour, size and material; nothing overlaps another object or blocks a doorway.
4. **Passability** (:mod:`~metanav.sim.house.passability`) — where furniture would split a room and cut
   a door off, the floor object whose removal reconnects it is taken out, so every door (hence every
   room) stays reachable.

The types a house is made of (``Room``, ``Door``, ``Box``, ``ObjectInstance``, ``House``) and the scene
ids of seeded houses are in :mod:`~metanav.sim.house.model`; the package exports them with
``generate_house``, the names the rest of the simulator imports.

Coordinates follow :mod:`metanav.geometry`: y up, floor at y = 0, floor plane (x, z).
"""

from __future__ import annotations

from metanav.sim.house.generate import generate_house
from metanav.sim.house.model import (
    Box,
    Door,
    House,
    ObjectInstance,
    Room,
    scene_id_for_seed,
    seed_from_scene_id,
)

__all__ = [
    "Box",
    "Door",
    "House",
    "ObjectInstance",
    "Room",
    "generate_house",
    "scene_id_for_seed",
    "seed_from_scene_id",
]
