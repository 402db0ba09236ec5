"""Pass 2 of a house, doors and walls: a door on every room/hallway boundary, extra doors between
neighbouring rooms (loops), some narrow; every rectangle edge becomes a wall of the configured
thickness, collinear edges are merged and door openings cut out (with a lintel above each door).
"""

from __future__ import annotations

import numpy as np

from metanav.sim.config import SimConfig
from metanav.sim.house.layout import GRID, snapped_uniform
from metanav.sim.house.model import Box, Door, Room

DOOR_MARGIN_M = 0.3  # door edges keep this far from room corners


def _shared_span(a: Room, b: Room) -> tuple[str, float, float, float] | None:
    """The boundary two touching rectangles share: (orient, coord, start, end), or None."""
    eps = 1e-6
    for ax, bx in ((a.x1, b.x0), (a.x0, b.x1)):
        if abs(ax - bx) < eps:
            s, e = max(a.z0, b.z0), min(a.z1, b.z1)
            if e - s > eps:
                return ("v", ax, s, e)
    for az, bz in ((a.z1, b.z0), (a.z0, b.z1)):
        if abs(az - bz) < eps:
            s, e = max(a.x0, b.x0), min(a.x1, b.x1)
            if e - s > eps:
                return ("h", az, s, e)
    return None


def _door_on(rng: np.random.Generator, cfg: SimConfig, a: Room, b: Room, door_id: int, width: float | None = None) -> Door | None:
    span = _shared_span(a, b)
    if span is None:
        return None
    orient, coord, s, e = span
    narrow = width is None and rng.random() < cfg.narrow_door_prob
    if width is None:
        width = cfg.narrow_door_width_m if narrow else snapped_uniform(rng, cfg.door_width_min_m, cfg.door_width_max_m)
    lo = s + DOOR_MARGIN_M + cfg.wall_thickness_m / 2 + width / 2
    hi = e - DOOR_MARGIN_M - cfg.wall_thickness_m / 2 - width / 2
    if hi < lo:
        return None
    center = float(rng.uniform(lo, hi))
    return Door(door_id, orient, coord, center, width, (a.room_id, b.room_id), narrow)


def _connected(n: int, edges: list[tuple[int, int]]) -> bool:
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in edges:
        parent[find(a)] = find(b)
    return len({find(i) for i in range(n)}) == 1


def place_doors(rng: np.random.Generator, cfg: SimConfig, rooms: list[Room]) -> list[Door]:
    """Doors of the house: hallway junctions, a door from every side room into its parent and from every
    main room into a hallway (some rooms with a loop door go without), loop doors between neighbouring
    main rooms, then hallway doors until every room is reachable (``door_id`` is the index in the list)."""
    doors: list[Door] = []
    halls = [r for r in rooms if r.is_corridor]
    for i, ha in enumerate(halls):  # hallway junctions: open over the narrower hallway's width
        for hb in halls[i + 1:]:
            span = _shared_span(ha, hb)
            if span is not None:
                width = span[3] - span[2] - cfg.wall_thickness_m
                doors.append(Door(len(doors), span[0], span[1], (span[2] + span[3]) / 2, width, (ha.room_id, hb.room_id)))
    loop_doors: list[Door] = []
    rest = [r for r in rooms if not r.is_corridor]
    for i, a in enumerate(rest):  # extra doors between neighbouring main rooms make loops
        for b in rest[i + 1:]:
            if a.parent_room is None and b.parent_room is None and rng.random() < cfg.loop_door_prob:
                door = _door_on(rng, cfg, a, b, -1)
                if door is not None:
                    loop_doors.append(door)
    for room in rest:
        if room.parent_room is not None:
            door = _door_on(rng, cfg, room, rooms[room.parent_room], -1)
            if door is not None:
                doors.append(door)
            continue
        has_loop = any(room.room_id in d.rooms for d in loop_doors)
        skip = has_loop and rng.random() < cfg.corridor_door_skip_prob
        candidates = [h for h in halls if _shared_span(room, h) is not None]
        if candidates and not skip:
            door = _door_on(rng, cfg, room, candidates[int(rng.integers(len(candidates)))], -1)
            if door is not None:
                doors.append(door)
    doors += loop_doors
    # make sure every room is reachable: add hallway doors to rooms that are cut off
    for room in rest:
        if _connected(len(rooms), [d.rooms for d in doors]):
            break
        if room.parent_room is None:
            for hall in halls:
                door = _door_on(rng, cfg, room, hall, -1)
                if door is not None:
                    doors.append(door)
                    break
    for i, door in enumerate(doors):
        door.door_id = i
    return doors


def _merge_intervals(items: list[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[list[float]] = []
    for s, e in sorted(items):
        if merged and s <= merged[-1][1] + 1e-6:
            merged[-1][1] = max(merged[-1][1], e)
        else:
            merged.append([s, e])
    return [(s, e) for s, e in merged]


def build_walls(cfg: SimConfig, rooms: list[Room], doors: list[Door]) -> list[Box]:
    """Every rectangle edge is a wall; collinear edges merge; door openings are cut with a lintel."""
    t, h, dh = cfg.wall_thickness_m, cfg.wall_height_m, cfg.door_height_m
    lines: dict[tuple[str, int], list[tuple[float, float]]] = {}
    for r in rooms:
        lines.setdefault(("h", round(r.z0 / GRID)), []).append((r.x0, r.x1))
        lines.setdefault(("h", round(r.z1 / GRID)), []).append((r.x0, r.x1))
        lines.setdefault(("v", round(r.x0 / GRID)), []).append((r.z0, r.z1))
        lines.setdefault(("v", round(r.x1 / GRID)), []).append((r.z0, r.z1))
    boxes: list[Box] = []

    def add(orient: str, c: float, a0: float, a1: float, y0: float, y1: float) -> None:
        if a1 - a0 <= 1e-6:
            return
        if orient == "h":
            boxes.append(Box(np.array([a0, y0, c - t / 2]), np.array([a1, y1, c + t / 2])))
        else:
            boxes.append(Box(np.array([c - t / 2, y0, a0]), np.array([c + t / 2, y1, a1])))

    for (orient, key), spans in sorted(lines.items()):
        c = key * GRID
        cuts = sorted(
            (d.center - d.width / 2, d.center + d.width / 2)
            for d in doors
            if d.orient == orient and round(d.coord / GRID) == key
        )
        for s, e in _merge_intervals(spans):
            pieces = [[s - t / 2, e + t / 2]]  # outer ends overlap the perpendicular walls at corners
            for c0, c1 in cuts:
                if c1 <= s or c0 >= e:
                    continue
                last = pieces.pop()
                pieces += [[last[0], c0], [c1, last[1]]]
                add(orient, c, c0, c1, dh, h)  # lintel
            for a0, a1 in pieces:
                add(orient, c, a0, a1, 0.0, h)
    return boxes
