"""Pass 3 of a house, the objects: per room, categories drawn from the vocabulary's room priors
(occasionally one that breaks them), placed against walls, free-standing, mounted on walls or on top of
supports, with companions (chairs around a table, nightstands beside a bed). Every instance has a
colour, size and material; nothing overlaps another object or blocks a doorway.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from metanav.sim.config import SimConfig
from metanav.sim.house.model import Box, Door, ObjectInstance, Room
from metanav.sim.vocabulary import CategorySpec, Vocabulary

DOOR_ZONE_DEPTH_M = 0.9  # no furniture within this of a door, on both sides
# Height of the usable top of a support as a fraction of its height (default 1.0).
SURFACE_TOP = {"sofa": 0.58, "armchair": 0.58, "bed": 0.46, "shelf": 0.2, "bench": 1.0, "toilet": 1.0}


@dataclass
class _Placer:
    rng: np.random.Generator
    cfg: SimConfig
    vocab: Vocabulary
    rooms: list[Room]
    door_zones: list[Box]
    objects: list[ObjectInstance] = field(default_factory=list)

    def interior(self, room: Room) -> tuple[float, float, float, float]:
        g = self.cfg.wall_thickness_m / 2 + 0.03
        return room.x0 + g, room.z0 + g, room.x1 - g, room.z1 - g

    def attributes(self, spec: CategorySpec) -> tuple[np.ndarray, str, str, str]:
        scale = float(self.rng.uniform(0.8, 1.25))
        label = "small" if scale < 0.92 else ("large" if scale > 1.1 else "medium")
        dims = np.array(spec.size) * scale
        color = str(self.rng.choice(spec.colors))
        material = str(self.rng.choice(spec.materials))
        return dims, color, material, label

    def free_of_collisions(self, obj: ObjectInstance, allow: set[int]) -> bool:
        box = obj.aabb
        x0, z0, x1, z1 = self.interior(self.rooms[obj.room_id])
        if obj.placement != "surface" and not (box.lo[0] >= x0 - 1e-6 and box.hi[0] <= x1 + 1e-6 and box.lo[2] >= z0 - 1e-6 and box.hi[2] <= z1 + 1e-6):
            return False
        spec = self.vocab.category(obj.category)
        if not spec.walkable:
            if any(box.overlaps(z) for z in self.door_zones):
                return False
            if self.rooms[obj.room_id].is_corridor and obj.placement in ("wall", "free"):
                hall = self.rooms[obj.room_id]
                if min(hall.x1 - hall.x0, hall.z1 - hall.z0) - min(box.hi[0] - box.lo[0], box.hi[2] - box.lo[2]) < 0.9:
                    return False
        for other in self.objects:
            if other.instance_id in allow or (spec.walkable != self.vocab.category(other.category).walkable):
                continue
            if box.overlaps(other.aabb, margin=-0.005):
                return False
        return True

    def new(self, spec: CategorySpec, room: Room, center: tuple[float, float], base_y: float, yaw: float,
            attrs: tuple[np.ndarray, str, str, str], placement: str, parent: int | None) -> ObjectInstance:
        iid = len(self.objects) + 1
        return ObjectInstance(
            iid, f"{spec.name.replace(' ', '_')}_{iid}", spec.name, room.room_id, np.array(center, dtype=float),
            float(base_y), float(yaw), attrs[0], attrs[1], attrs[2], attrs[3], placement, parent,
        )

    def commit(self, obj: ObjectInstance, allow: set[int]) -> ObjectInstance | None:
        if self.free_of_collisions(obj, allow):
            self.objects.append(obj)
            return obj
        return None

    # --- placements ---------------------------------------------------------------------------
    def against_wall(self, spec: CategorySpec, room: Room, mounted: bool) -> ObjectInstance | None:
        attrs = self.attributes(spec)
        w, _, d = attrs[0]
        x0, z0, x1, z1 = self.interior(room)
        for _ in range(25):
            side = int(self.rng.integers(4))
            yaw = (0.0, math.pi, math.pi / 2, -math.pi / 2)[side]
            if side in (0, 1):
                if x1 - x0 < w:
                    continue
                cx = float(self.rng.uniform(x0 + w / 2, x1 - w / 2))
                cz = z0 + d / 2 if side == 0 else z1 - d / 2
            else:
                if z1 - z0 < w:
                    continue
                cz = float(self.rng.uniform(z0 + w / 2, z1 - w / 2))
                cx = x0 + d / 2 if side == 2 else x1 - d / 2
            base = float(self.rng.uniform(*spec.mount_height)) if mounted else 0.0
            obj = self.new(spec, room, (cx, cz), base, yaw, attrs, "mounted" if mounted else "wall", None)
            if self.commit(obj, set()):
                return obj
        return None

    def free_standing(self, spec: CategorySpec, room: Room) -> ObjectInstance | None:
        attrs = self.attributes(spec)
        x0, z0, x1, z1 = self.interior(room)
        margin = 0.25 if spec.walkable else 0.75
        for _ in range(25):
            yaw = float(self.rng.choice([0.0, math.pi / 2]))
            w, _, d = attrs[0]
            ex, ez = (d, w) if yaw else (w, d)
            lo_x, hi_x = x0 + margin + ex / 2, x1 - margin - ex / 2
            lo_z, hi_z = z0 + margin + ez / 2, z1 - margin - ez / 2
            if hi_x < lo_x or hi_z < lo_z:
                continue
            c = (float(self.rng.uniform(lo_x, hi_x)), float(self.rng.uniform(lo_z, hi_z)))
            obj = self.new(spec, room, c, 0.0, yaw, attrs, "free", None)
            if self.commit(obj, set()):
                return obj
        return None

    def on_top(self, spec: CategorySpec, room: Room, support: ObjectInstance | None = None) -> ObjectInstance | None:
        if support is None:
            options = [o for o in self.objects if o.room_id == room.room_id and o.category in spec.supports]
            if not options:
                return None
            support = options[int(self.rng.integers(len(options)))]
        attrs = self.attributes(spec)
        w, _, d = attrs[0]
        sw, sh, sd = support.dims
        if w > sw * 0.95 or d > sd * 0.95:
            attrs = (attrs[0] * min(0.9 * sw / w, 0.9 * sd / d), *attrs[1:])
            w, _, d = attrs[0]
        top = support.base_y + sh * SURFACE_TOP.get(support.category, 1.0)
        c, s = math.cos(support.yaw), math.sin(support.yaw)
        for _ in range(15):
            lx = float(self.rng.uniform(-(sw - w) / 2, (sw - w) / 2))
            lz = float(self.rng.uniform(-(sd - d) / 2, (sd - d) / 2))
            if support.category == "bed":
                lz = -0.33 * sd
            elif support.category in ("sofa", "armchair"):
                lz = -0.1 * sd
            # local -> world with the support's yaw (R_y: local x -> (cos, 0, -sin), local z -> (sin, 0, cos))
            wx = support.center_xz[0] + c * lx + s * lz
            wz = support.center_xz[1] - s * lx + c * lz
            obj = self.new(spec, room, (wx, wz), top, support.yaw, attrs, "surface", support.instance_id)
            if self.commit(obj, {support.instance_id}):
                return obj
        return None

    def companion(self, parent: ObjectInstance, name: str, mode: str) -> None:
        spec = self.vocab.category(name)
        room = self.rooms[parent.room_id]
        if mode == "on":
            self.on_top(spec, room, parent)
            return
        w, _, d = parent.dims
        fwd = np.array([math.sin(parent.yaw), math.cos(parent.yaw)])
        right = np.array([math.cos(parent.yaw), -math.sin(parent.yaw)])
        attrs = self.attributes(spec)
        cw, _, cd = attrs[0]
        poses: list[tuple[np.ndarray, float]] = []
        if mode == "sides":
            for sgn in (-1, 1):
                poses.append((parent.center_xz + right * sgn * (w / 2 + cw / 2 + 0.05) + fwd * (cd / 2 - d / 2), parent.yaw))
        elif mode == "front":
            gap = {"office chair": -0.15, "rug": -0.2}.get(name, 0.35)
            facing = parent.yaw + (math.pi if name in ("office chair", "stool") else 0.0)
            poses.append((parent.center_xz + fwd * (d / 2 + gap + cd / 2), facing))
        elif mode == "around":
            per_side = max(1, int(w // 0.65))
            for sgn in (-1, 1):
                for k in range(per_side):
                    off = (k + 0.5) / per_side * w - w / 2
                    poses.append((parent.center_xz + right * off + fwd * sgn * (d / 2 + cd / 2 - 0.12), parent.yaw + (math.pi if sgn > 0 else 0.0)))
        for center, yaw in poses:
            if mode == "sides" and self.rng.random() > 0.8:
                continue
            yaw = _snap_yaw(yaw)
            obj = self.new(spec, room, (float(center[0]), float(center[1])), 0.0, yaw, attrs, "wall" if mode == "sides" else "free", parent.instance_id)
            self.commit(obj, {parent.instance_id})


def _snap_yaw(yaw: float) -> float:
    quarter = round(yaw / (math.pi / 2))
    return ((quarter + 2) % 4 - 2) * (math.pi / 2)


def _door_zones(cfg: SimConfig, doors: list[Door]) -> list[Box]:
    zones = []
    for d in doors:
        half_w, depth = d.width / 2 + 0.15, DOOR_ZONE_DEPTH_M + cfg.wall_thickness_m / 2
        if d.orient == "h":
            zones.append(Box(np.array([d.center - half_w, 0.0, d.coord - depth]), np.array([d.center + half_w, cfg.door_height_m, d.coord + depth])))
        else:
            zones.append(Box(np.array([d.coord - depth, 0.0, d.center - half_w]), np.array([d.coord + depth, cfg.door_height_m, d.center + half_w])))
    return zones


_ORDER = {"free": 0, "wall": 1, "mounted": 2, "surface": 3}


def furnish(rng: np.random.Generator, cfg: SimConfig, vocab: Vocabulary, rooms: list[Room], doors: list[Door]) -> list[ObjectInstance]:
    """Objects of every room. Categories go in placement order (free-standing, against a wall, mounted,
    on a surface: supports exist before what stands on them), larger footprints first; each instance
    keeps clear of the others and of the door zones."""
    placer = _Placer(rng, cfg, vocab, rooms, _door_zones(cfg, doors))
    specs = sorted(vocab.categories.values(), key=lambda s: (_ORDER[s.placement], -s.size[0] * s.size[2]))
    for room in rooms:
        for spec in specs:
            prior = spec.rooms.get(room.room_type)
            if prior is None or rng.random() >= prior[0]:
                continue
            for _ in range(int(rng.integers(prior[1], prior[2] + 1))):
                _place(placer, spec, room)
        if rng.random() < cfg.prior_violation_prob:  # a fridge in the office: priors only usually hold
            odd = [s for s in specs if s.rooms and room.room_type not in s.rooms and s.placement in ("wall", "surface") and s.size[0] < 1.3]
            for _ in range(6):  # a few draws: surface objects need a support in this room
                before = len(placer.objects)
                _place(placer, odd[int(rng.integers(len(odd)))], room)
                if len(placer.objects) > before:
                    break
    return placer.objects


def _place(placer: _Placer, spec: CategorySpec, room: Room) -> None:
    if spec.placement == "surface":
        obj = placer.on_top(spec, room)
    elif spec.placement == "free":
        obj = placer.free_standing(spec, room)
    else:
        obj = placer.against_wall(spec, room, mounted=spec.placement == "mounted")
    if obj is None:
        return
    for name, mode, prob in spec.companions:
        if placer.rng.random() < prob:
            placer.companion(obj, name, mode)
