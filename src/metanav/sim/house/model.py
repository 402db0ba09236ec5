"""The types a house is made of — rooms, doors, axis-aligned boxes (walls, lintels, door zones), object
instances and the ``House`` that holds them — and the scene id that names a seeded house.

Coordinates follow :mod:`metanav.geometry`: y up, floor at y = 0, floor plane (x, z), metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from metanav.sim.config import SimConfig
from metanav.sim.vocabulary import Vocabulary, load_vocabulary


def scene_id_for_seed(seed: int) -> str:
    """Scene id of an embedded house (``embedded/seed-00042``); the house is regenerated from it."""
    return f"embedded/seed-{int(seed):05d}"


def seed_from_scene_id(scene_id: str) -> int:
    """The seed of an embedded scene id (inverse of ``scene_id_for_seed``); ValueError for any other id."""
    prefix = "embedded/seed-"
    if not scene_id.startswith(prefix) or not scene_id[len(prefix):].isdigit():
        raise ValueError(f"not an embedded scene id: {scene_id!r} (expected 'embedded/seed-<digits>')")
    return int(scene_id[len(prefix):])


@dataclass
class Room:
    room_id: int
    name: str
    room_type: str
    x0: float
    z0: float
    x1: float
    z1: float
    is_corridor: bool = False
    parent_room: int | None = None  # side rooms: the room they open into

    @property
    def center(self) -> np.ndarray:
        return np.array([(self.x0 + self.x1) / 2.0, 0.0, (self.z0 + self.z1) / 2.0])

    @property
    def area_m2(self) -> float:
        return (self.x1 - self.x0) * (self.z1 - self.z0)

    def contains(self, x: float, z: float, margin: float = 0.0) -> bool:
        return self.x0 + margin <= x <= self.x1 - margin and self.z0 + margin <= z <= self.z1 - margin

    def overlaps(self, other: Room, eps: float = 1e-6) -> bool:
        return (
            self.x0 < other.x1 - eps and other.x0 < self.x1 - eps and self.z0 < other.z1 - eps and other.z0 < self.z1 - eps
        )


@dataclass
class Door:
    """An opening in the wall on the line ``x = coord`` (orient "v") or ``z = coord`` (orient "h")."""

    door_id: int
    orient: str
    coord: float
    center: float
    width: float
    rooms: tuple[int, int]
    narrow: bool = False

    @property
    def position(self) -> np.ndarray:
        if self.orient == "h":
            return np.array([self.center, 0.0, self.coord])
        return np.array([self.coord, 0.0, self.center])


@dataclass
class Box:
    """Axis-aligned box (walls, lintels, door zones)."""

    lo: np.ndarray
    hi: np.ndarray

    @cached_property
    def _floats(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.lo) + tuple(float(v) for v in self.hi)

    def overlaps(self, other: Box, margin: float = 0.0) -> bool:
        a, b = self._floats, other._floats  # plain floats: this runs ~10^4 times per house
        return all(a[i] < b[i + 3] + margin and b[i] < a[i + 3] + margin for i in range(3))


@dataclass
class ObjectInstance:
    instance_id: int
    object_id: str
    category: str
    room_id: int
    center_xz: np.ndarray  # footprint centre (x, z)
    base_y: float
    yaw: float  # radians about +y; the object's front (+z local) faces (sin yaw, 0, cos yaw)
    dims: np.ndarray  # width (local x), height, depth (local z), metres
    color: str
    material: str
    size_label: str
    placement: str
    parent: int | None = None  # instance this stands on or belongs to (support, table of a chair)

    @cached_property
    def aabb(self) -> Box:
        w, h, d = self.dims
        quarter = abs(math.sin(self.yaw)) > 0.5
        ex, ez = (d, w) if quarter else (w, d)
        x, z = self.center_xz
        return Box(np.array([x - ex / 2, self.base_y, z - ez / 2]), np.array([x + ex / 2, self.base_y + h, z + ez / 2]))

    @cached_property
    def position(self) -> np.ndarray:
        """3D centre of the bounding box (GOAT-Bench's goal ``position``)."""
        b = self.aabb
        return (b.lo + b.hi) / 2.0

    def describe_short(self) -> str:
        return f"{self.color} {self.category}"


@dataclass
class House:
    seed: int
    config: SimConfig
    rooms: list[Room]
    doors: list[Door]
    walls: list[Box]
    objects: list[ObjectInstance]
    vocabulary: Vocabulary = field(repr=False, default_factory=load_vocabulary)

    @property
    def scene_id(self) -> str:
        return scene_id_for_seed(self.seed)

    @property
    def wall_height(self) -> float:
        return self.config.wall_height_m

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) floor-plane corners (x, z) of the house including walls."""
        t = self.config.wall_thickness_m
        lo = np.array([min(r.x0 for r in self.rooms), min(r.z0 for r in self.rooms)]) - t
        hi = np.array([max(r.x1 for r in self.rooms), max(r.z1 for r in self.rooms)]) + t
        return lo, hi

    @property
    def area_m2(self) -> float:
        return float(sum(r.area_m2 for r in self.rooms))

    def room_at(self, point: np.ndarray) -> Room | None:
        x, z = float(point[0]), float(point[-1])
        for room in self.rooms:
            if room.contains(x, z):
                return room
        return None

    def room(self, room_id: int) -> Room:
        return self.rooms[room_id]

    def object_by_instance(self, instance_id: int) -> ObjectInstance:
        for obj in self.objects:
            if obj.instance_id == instance_id:
                return obj
        raise KeyError(f"no object with instance id {instance_id}")

    def objects_of(self, category: str) -> list[ObjectInstance]:
        return [o for o in self.objects if o.category == category]

    def categories(self) -> dict[int, str]:
        """Instance id → category: the semantic sensor's table (ground-truth perception)."""
        return {o.instance_id: o.category for o in self.objects}
