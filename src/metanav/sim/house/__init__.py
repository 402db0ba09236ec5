"""Procedural, seeded one-floor houses (``generate_house``) and the types they are made of."""

from __future__ import annotations

from metanav.sim.house.furnishing import generate_house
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
