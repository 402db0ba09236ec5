"""Pass 1 of a house, the layout: a hallway spine (plus a perpendicular branch in larger houses) with
main rooms packed along both sides, and small side rooms (closets, en-suite bathrooms) attached to main
rooms so they are reached only through them (dead ends whose contents are only visible from inside);
then a type (larger rooms get the usually larger types) and a name for every room.

Rooms are axis-aligned rectangles in metres with their edges on the 5 cm ``GRID``, so that the walls of
touching rooms are collinear and merge exactly (:mod:`metanav.sim.house.openings`).
"""

from __future__ import annotations

import numpy as np

from metanav.sim.config import SimConfig
from metanav.sim.house.model import Room
from metanav.sim.vocabulary import Vocabulary

GRID = 0.05  # layout coordinates are snapped to 5 cm so collinear walls merge exactly


def _snap(v: float) -> float:
    return round(v / GRID) * GRID


def snapped_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    """A uniform draw from [lo, hi) metres snapped to the layout ``GRID`` (rooms and doors share it)."""
    return _snap(float(rng.uniform(lo, hi)))


def _fits(rect: Room, rooms: list[Room]) -> bool:
    return not any(rect.overlaps(r) for r in rooms)


def _corridors(rng: np.random.Generator, cfg: SimConfig, n_main: int) -> list[Room]:
    wc = snapped_uniform(rng, cfg.corridor_width_min_m, cfg.corridor_width_max_m)
    length = _snap(float(np.clip(n_main * 2.6 * rng.uniform(0.85, 1.15), 6.0, 19.0)))
    halls = [Room(0, "hallway", "hallway", 0.0, 0.0, length, wc, is_corridor=True)]
    if n_main >= 6 or rng.random() < 0.3:
        wb = snapped_uniform(rng, cfg.corridor_width_min_m, cfg.corridor_width_max_m)
        xj = snapped_uniform(rng, 0.3 * length, 0.7 * length - wb)
        lb = snapped_uniform(rng, 3.5, 3.5 + 0.6 * n_main)
        if rng.random() < 0.5:
            halls.append(Room(1, "hallway", "hallway", xj, wc, xj + wb, wc + lb, is_corridor=True))
        else:
            halls.append(Room(1, "hallway", "hallway", xj, -lb, xj + wb, 0.0, is_corridor=True))
    return halls


def _slots_along(hall: Room, side: int) -> tuple[str, float, float, float, int]:
    """(axis of the hallway, fixed coordinate of the side, start, end, outward sign)."""
    horizontal = (hall.x1 - hall.x0) >= (hall.z1 - hall.z0)
    if horizontal:
        return ("x", hall.z0 if side == 0 else hall.z1, hall.x0, hall.x1, -1 if side == 0 else 1)
    return ("z", hall.x0 if side == 0 else hall.x1, hall.z0, hall.z1, -1 if side == 0 else 1)


def _pack_side(rng: np.random.Generator, cfg: SimConfig, hall: Room, side: int, rooms: list[Room], limit: int) -> list[Room]:
    axis, fixed, start, end, sign = _slots_along(hall, side)
    placed: list[Room] = []
    pos = start - _snap(float(rng.uniform(0.0, 0.8)))
    while pos < end - 1.6 and len(placed) < limit:
        accepted = None
        for _ in range(4):
            w = snapped_uniform(rng, cfg.room_size_min_m, cfg.room_size_max_m)
            d = snapped_uniform(rng, cfg.room_size_min_m, cfg.room_size_max_m)
            a0, a1 = pos, pos + w
            if min(a1, end) - max(a0, start) < 1.6:  # too little of it touches the hallway for a door
                break
            b0, b1 = (fixed - d, fixed) if sign < 0 else (fixed, fixed + d)
            rect = Room(-1, "", "", a0, b0, a1, b1) if axis == "x" else Room(-1, "", "", b0, a0, b1, a1)
            if _fits(rect, rooms + placed):
                accepted = rect
                break
        if accepted is None:
            pos += 0.5
            continue
        placed.append(accepted)
        pos = (accepted.x1 if axis == "x" else accepted.z1)
    return placed


def _side_room(rng: np.random.Generator, cfg: SimConfig, parent: Room, rooms: list[Room]) -> Room | None:
    for _ in range(12):
        side = int(rng.integers(4))
        w = snapped_uniform(rng, cfg.side_room_size_min_m, cfg.side_room_size_max_m)
        d = snapped_uniform(rng, cfg.side_room_size_min_m, cfg.side_room_size_max_m)
        if side in (0, 1):  # north / south of the parent, along x
            if parent.x1 - parent.x0 < w:
                continue
            x0 = snapped_uniform(rng, parent.x0, parent.x1 - w)
            z0, z1 = (parent.z0 - d, parent.z0) if side == 0 else (parent.z1, parent.z1 + d)
            rect = Room(-1, "", "", x0, z0, x0 + w, z1)
        else:
            if parent.z1 - parent.z0 < w:
                continue
            z0 = snapped_uniform(rng, parent.z0, parent.z1 - w)
            x0, x1 = (parent.x0 - d, parent.x0) if side == 2 else (parent.x1, parent.x1 + d)
            rect = Room(-1, "", "", x0, z0, x1, z0 + w)
        if _fits(rect, rooms):
            rect.parent_room = parent.room_id
            return rect
    return None


def _assign_types(rng: np.random.Generator, vocab: Vocabulary, mains: list[Room], sides: list[Room]) -> None:
    base = ["living room", "kitchen", "bedroom", "bathroom"]
    extra_types = ["bedroom", "dining room", "office", "bathroom", "laundry room"]
    weights = np.array([0.38, 0.24, 0.24, 0.08, 0.06])
    types = base[: len(mains)]
    while len(types) < len(mains):
        types.append(extra_types[int(rng.choice(len(extra_types), p=weights / weights.sum()))])
    # larger rooms get the types that are usually larger (with noise, so priors only usually hold)
    typical = {t: sum(vocab.rooms[t].size_range) for t in types}
    types.sort(key=lambda t: typical[t] + rng.uniform(0, 1.2), reverse=True)
    for room, rtype in zip(sorted(mains, key=lambda r: -r.area_m2), types):
        room.room_type = rtype
    # side rooms fit the room they open into: a walk-in closet or en-suite bathroom off a bedroom,
    # a laundry or pantry off the kitchen
    side_types = {
        "bedroom": (["closet", "bathroom"], [0.65, 0.35]),
        "kitchen": (["laundry room", "closet"], [0.6, 0.4]),
        "bathroom": (["closet", "laundry room"], [0.6, 0.4]),
    }
    rooms_by_id = {r.room_id: r for r in mains}
    for room in sides:
        parent = rooms_by_id.get(room.parent_room) if room.parent_room is not None else None
        names, probs = side_types.get(parent.room_type if parent else "", (["closet", "laundry room"], [0.7, 0.3]))
        room.room_type = str(rng.choice(names, p=probs))
    counts: dict[str, int] = {}
    total = {t: sum(1 for r in mains + sides if r.room_type == t) for t in vocab.rooms}
    for room in mains + sides:
        counts[room.room_type] = counts.get(room.room_type, 0) + 1
        suffix = f" {counts[room.room_type]}" if total[room.room_type] > 1 else ""
        room.name = room.room_type + suffix


def lay_out_rooms(rng: np.random.Generator, cfg: SimConfig, vocab: Vocabulary) -> list[Room]:
    """The rooms of a house in metres on the ``GRID``: hallways, main rooms along them, then side rooms
    (``room_id`` is the index in the list); each room gets its type and name."""
    if cfg.min_rooms < 1 or cfg.max_rooms < cfg.min_rooms:
        raise ValueError(f"sim.min_rooms/max_rooms must satisfy 1 <= min <= max, got {cfg.min_rooms}, {cfg.max_rooms}")
    n_rooms = int(rng.integers(cfg.min_rooms, cfg.max_rooms + 1))
    n_side = round(n_rooms * cfg.side_room_fraction * float(rng.uniform(0.5, 1.5)))
    n_side = min(n_side, n_rooms - min(n_rooms, 3))
    n_main = n_rooms - n_side
    halls = _corridors(rng, cfg, n_main)
    rooms: list[Room] = list(halls)
    mains: list[Room] = []
    sides_order = [(h, s) for h in halls for s in (0, 1)]
    order = rng.permutation(len(sides_order))
    for _round in range(2):
        for idx in order:
            hall, side = sides_order[int(idx)]
            if len(mains) >= n_main:
                break
            new = _pack_side(rng, cfg, hall, side, rooms, n_main - len(mains))
            rooms += new
            mains += new
    for i, room in enumerate(rooms):
        room.room_id = i
    n_side = n_rooms - len(mains)  # rooms that found no hallway slot become side rooms
    sides: list[Room] = []
    for _ in range(n_side * 3):
        if len(sides) >= n_side or not mains:
            break
        parent = mains[int(rng.integers(len(mains)))]
        new_room = _side_room(rng, cfg, parent, rooms)
        if new_room is not None:
            new_room.room_id = len(rooms)
            rooms.append(new_room)
            sides.append(new_room)
    _assign_types(rng, vocab, mains, sides)
    return rooms
