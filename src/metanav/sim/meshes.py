"""Triangle meshes of a house: floors, ceilings, walls and objects built from primitives.

One flat triangle soup per house with per-triangle instance id, colour, kind and surface, so that a
single ray-cast returns everything a view needs (the primitive id indexes these arrays). Objects are
built from their category's recipe (boxes, cylinders, ellipsoids, cones), so categories differ in
shape. ``color`` is each triangle's flat base colour (GLB export, flat shading); ``surface`` indexes
the procedural appearance of :mod:`metanav.sim.materials` (seeded per instance and per room).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from metanav.sim.house import Box, House, ObjectInstance
from metanav.sim.materials import Surface, SurfaceTable, floor_surface, object_part_surfaces, wall_surface
from metanav.sim.states import apply_state, object_state

KIND_FLOOR, KIND_CEILING, KIND_WALL, KIND_OBJECT, KIND_WALKABLE = 0, 1, 2, 3, 4

MATERIAL_RGB = {
    "wood": (104, 70, 42), "metal": (150, 152, 158), "glass": (172, 204, 214), "ceramic": (226, 226, 220),
    "marble": (216, 214, 208), "stone": (140, 134, 128), "wicker": (168, 128, 78),
}
ACCENT_RGB = (232, 230, 220)
DARK_RGB = (40, 40, 44)
FOLIAGE_RGB = (58, 122, 52)


@dataclass
class SceneMesh:
    vertices: np.ndarray  # (V, 3) float32
    triangles: np.ndarray  # (T, 3) int32
    instance: np.ndarray  # (T,) int32, 0 = structure
    color: np.ndarray  # (T, 3) uint8
    kind: np.ndarray  # (T,) uint8
    surface: np.ndarray  # (T,) int32, index into ``surfaces``
    surfaces: SurfaceTable

    @property
    def num_triangles(self) -> int:
        return int(self.triangles.shape[0])

    def select(self, mask: np.ndarray) -> SceneMesh:
        """The sub-mesh of the triangles in ``mask`` (vertices are shared; unused ones stay)."""
        return SceneMesh(self.vertices, self.triangles[mask], self.instance[mask], self.color[mask], self.kind[mask],
                         self.surface[mask], self.surfaces)

    @property
    def nbytes(self) -> int:
        arrays = (self.vertices, self.triangles, self.instance, self.color, self.kind, self.surface)
        return sum(a.nbytes for a in arrays) + self.surfaces.nbytes


# --------------------------------------------------------------------------------------------------
# unit primitives (centred at the origin, extent [-0.5, 0.5]^3)
# --------------------------------------------------------------------------------------------------


@cache
def unit_primitive(shape: str) -> tuple[np.ndarray, np.ndarray]:
    if shape == "box":
        v = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], dtype=np.float64)
        f = np.array(
            [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
             [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], dtype=np.int32)
        return v, f
    n = 16
    ang = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    ring = np.stack([0.5 * np.cos(ang), np.zeros(n), 0.5 * np.sin(ang)], axis=1)
    idx = np.arange(n)
    nxt = (idx + 1) % n
    if shape == "cyl":
        v = np.concatenate([ring + [0, -0.5, 0], ring + [0, 0.5, 0], [[0, -0.5, 0], [0, 0.5, 0]]])
        side = np.concatenate([np.stack([idx, nxt, idx + n], 1), np.stack([nxt, nxt + n, idx + n], 1)])
        caps = np.concatenate([np.stack([np.full(n, 2 * n), nxt, idx], 1), np.stack([np.full(n, 2 * n + 1), idx + n, nxt + n], 1)])
        return v, np.concatenate([side, caps]).astype(np.int32)
    if shape == "zcyl":  # a disc facing forward (clock faces, washer doors, speaker cones)
        v, f = unit_primitive("cyl")
        return v[:, [0, 2, 1]].copy(), f[:, ::-1].copy()
    if shape == "cone":  # a truncated cone (lamp shades, bowls): bottom radius 0.5, top radius 0.3
        v = np.concatenate([ring + [0, -0.5, 0], ring * 0.6 + [0, 0.5, 0], [[0, -0.5, 0], [0, 0.5, 0]]])
        side = np.concatenate([np.stack([idx, nxt, idx + n], 1), np.stack([nxt, nxt + n, idx + n], 1)])
        caps = np.concatenate([np.stack([np.full(n, 2 * n), nxt, idx], 1), np.stack([np.full(n, 2 * n + 1), idx + n, nxt + n], 1)])
        return v, np.concatenate([side, caps]).astype(np.int32)
    if shape == "sph":
        lat, lon = 8, 14
        verts = [[0, -0.5, 0]]
        for i in range(1, lat):
            phi = -math.pi / 2 + math.pi * i / lat
            for j in range(lon):
                th = 2 * math.pi * j / lon
                verts.append([0.5 * math.cos(phi) * math.cos(th), 0.5 * math.sin(phi), 0.5 * math.cos(phi) * math.sin(th)])
        verts.append([0, 0.5, 0])
        faces = []
        top = len(verts) - 1
        for j in range(lon):
            faces.append([0, 1 + (j + 1) % lon, 1 + j])
            faces.append([top, 1 + (lat - 2) * lon + j, 1 + (lat - 2) * lon + (j + 1) % lon])
        for i in range(lat - 2):
            for j in range(lon):
                a, b = 1 + i * lon + j, 1 + i * lon + (j + 1) % lon
                c, d = a + lon, b + lon
                faces += [[a, b, d], [a, d, c]]
        return np.array(verts, dtype=np.float64), np.array(faces, dtype=np.int32)
    raise ValueError(f"unknown primitive shape {shape!r}")


class _Builder:
    def __init__(self) -> None:
        self.v: list[np.ndarray] = []
        self.f: list[np.ndarray] = []
        self.inst: list[np.ndarray] = []
        self.col: list[np.ndarray] = []
        self.kind: list[np.ndarray] = []
        self.surf: list[np.ndarray] = []
        self.surfaces: list[Surface] = []
        self._surface_index: dict[int, int] = {}
        self.count = 0

    def surface_index(self, surface: Surface) -> int:
        """Index of ``surface`` in the table (parts sharing one Surface object share one entry)."""
        key = id(surface)
        if key not in self._surface_index:
            self._surface_index[key] = len(self.surfaces)
            self.surfaces.append(surface)
        return self._surface_index[key]

    def add(self, verts: np.ndarray, faces: np.ndarray, instance: int, color: np.ndarray, kind: int,
            surface: Surface | list[Surface]) -> None:
        """Add triangles; ``surface`` is one for all of them or one per triangle."""
        n = faces.shape[0]
        if isinstance(surface, Surface):
            self.surf.append(np.full(n, self.surface_index(surface), dtype=np.int32))
        else:
            self.surf.append(np.array([self.surface_index(s) for s in surface], dtype=np.int32))
        self.v.append(verts)
        self.f.append(faces + self.count)
        self.inst.append(np.full(n, instance, dtype=np.int32))
        col = np.asarray(color, dtype=np.uint8)
        self.col.append(np.broadcast_to(col, (n, 3)) if col.ndim == 1 else col)
        self.kind.append(np.full(n, kind, dtype=np.uint8))
        self.count += verts.shape[0]

    def build(self) -> SceneMesh:
        return SceneMesh(
            np.concatenate(self.v).astype(np.float32), np.concatenate(self.f).astype(np.int32),
            np.concatenate(self.inst), np.concatenate(self.col).astype(np.uint8), np.concatenate(self.kind),
            np.concatenate(self.surf), SurfaceTable.from_surfaces(self.surfaces),
        )


def _quad(x0: float, z0: float, x1: float, z1: float, y: float) -> tuple[np.ndarray, np.ndarray]:
    v = np.array([[x0, y, z0], [x1, y, z0], [x1, y, z1], [x0, y, z1]], dtype=np.float64)
    return v, np.array([[0, 2, 1], [0, 3, 2]], dtype=np.int32)


def _box_verts(box: Box) -> np.ndarray:
    v, _ = unit_primitive("box")
    return (box.lo + box.hi) / 2 + v * (box.hi - box.lo)


def _part_colors(obj: ObjectInstance, house: House) -> dict[str, np.ndarray]:
    p = np.array(house.vocabulary.colors[obj.color], dtype=np.float64)
    secondary = np.array(MATERIAL_RGB[obj.material]) if obj.material in MATERIAL_RGB else p * 0.62
    if np.abs(secondary - p).sum() < 60:  # keep parts distinguishable when material and colour agree
        secondary = p * 0.62
    return {"p": p, "s": secondary, "a": np.array(ACCENT_RGB, float), "d": np.array(DARK_RGB, float), "g": np.array(FOLIAGE_RGB, float)}


def object_mesh(obj: ObjectInstance, house: House) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(vertices, faces, rgb) per primitive of an instance, in world coordinates."""
    spec = house.vocabulary.category(obj.category)
    parts = house.vocabulary.recipes[spec.recipe]
    colors = _part_colors(obj, house)
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # R_y(yaw), as metanav.geometry
    origin = np.array([obj.center_xz[0], obj.base_y, obj.center_xz[1]])
    out = []
    for k, part in enumerate(parts):
        v, f = unit_primitive(part.shape)
        # later parts grow by a hair, so where two parts share a face plane (a blanket on a mattress,
        # a top slab on a body) the later one wins deterministically instead of z-fighting
        size = np.array(part.size) * obj.dims * (1.0 + 0.004 * k) + 0.0005 * k
        local = v * size + np.array(part.center) * obj.dims
        out.append((local @ rot.T + origin, f, np.clip(colors[part.role], 0, 255)))
    state = object_state(house.seed, obj.instance_id, obj.category)  # open/on/full: recolours only
    return apply_state(obj.category, state, [p.center for p in parts], out)


def appearance_seed(*keys: int) -> int:
    """A 31-bit seed for one instance's or room's appearance (house seed first)."""
    return int(np.random.SeedSequence([int(k) for k in keys]).generate_state(1)[0]) & 0x7FFFFFFF


def object_surfaces(obj: ObjectInstance, house: House) -> list[Surface]:
    """The procedural surface of each part of ``object_mesh(obj, house)``, in the object's own frame
    (origin at its bottom centre, turned by its yaw), seeded by the house seed and the instance id."""
    parts = house.vocabulary.recipes[house.vocabulary.category(obj.category).recipe]
    palette = list(house.vocabulary.colors.values())
    origin = (float(obj.center_xz[0]), float(obj.base_y), float(obj.center_xz[1]))
    return object_part_surfaces([p.role for p in parts], _part_colors(obj, house), obj.material, palette,
                                appearance_seed(house.seed, obj.instance_id, 1), origin, float(obj.yaw))


def _wall_face_rooms(box: Box, house: House) -> list[int | None]:
    """The room each face of a wall box faces (in unit_primitive("box") face order: -x, +x, -y, +y, -z, +z)."""
    center = (box.lo + box.hi) / 2
    half = (box.hi - box.lo) / 2
    normals = [(-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1)]
    rooms = []
    for n in normals:
        room = house.room_at(center + np.array(n) * (half + 0.05))
        rooms.append(None if room is None else room.room_id)
    return rooms


_FACE_OF_TRIANGLE = [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]  # unit box: 2 triangles per face
_NO_ROOM_WALL_RGB = (200, 200, 196)


def build_scene_mesh(house: House) -> SceneMesh:
    b = _Builder()
    vocab = house.vocabulary
    palette = list(vocab.colors.values())
    wall_surfaces: dict[int | None, Surface] = {}
    ceiling = wall_surface("ceiling", (238, 238, 234), appearance_seed(house.seed, 0, 4), palette)
    for room in house.rooms:
        spec = vocab.rooms[room.room_type]
        v, f = _quad(room.x0, room.z0, room.x1, room.z1, 0.0)
        b.add(v, f, 0, np.array(spec.floor_rgb), KIND_FLOOR,
              floor_surface(room.room_type, spec.floor_rgb, appearance_seed(house.seed, room.room_id, 2)))
        v, f = _quad(room.x0, room.z0, room.x1, room.z1, house.wall_height)
        b.add(v, f[:, ::-1], 0, np.array([238, 238, 234]), KIND_CEILING, ceiling)
        wall_surfaces[room.room_id] = wall_surface(room.room_type, spec.wall_rgb,
                                                   appearance_seed(house.seed, room.room_id, 3), palette)
    wall_surfaces[None] = wall_surface("none", _NO_ROOM_WALL_RGB, appearance_seed(house.seed, 0, 3), palette)
    _, box_faces = unit_primitive("box")
    for wall in house.walls:
        face_rooms = _wall_face_rooms(wall, house)
        rgb = [vocab.rooms[house.rooms[r].room_type].wall_rgb if r is not None else _NO_ROOM_WALL_RGB for r in face_rooms]
        colors = np.array([rgb[i] for i in _FACE_OF_TRIANGLE], dtype=np.uint8)
        b.add(_box_verts(wall), box_faces, 0, colors, KIND_WALL, [wall_surfaces[face_rooms[i]] for i in _FACE_OF_TRIANGLE])
    for obj in house.objects:
        kind = KIND_WALKABLE if vocab.category(obj.category).walkable else KIND_OBJECT
        for (v, f, rgb), surface in zip(object_mesh(obj, house), object_surfaces(obj, house), strict=True):
            b.add(v, f, obj.instance_id, rgb, kind, surface)
    return b.build()


def to_trimesh(mesh: SceneMesh):  # -> trimesh.Trimesh (import kept local: only export needs trimesh)
    """A trimesh with per-face colours, for GLB export and viewing in any 3D viewer."""
    import trimesh

    rgba = np.concatenate([mesh.color, np.full((mesh.num_triangles, 1), 255, np.uint8)], axis=1)
    # every face gets its own three vertices: glTF stores colours per vertex, and shared vertices
    # would blend the colours of neighbouring faces (a wall's two sides, a part and its neighbour)
    verts = mesh.vertices[mesh.triangles].reshape(-1, 3).astype(np.float64)
    faces = np.arange(len(verts), dtype=np.int64).reshape(-1, 3)
    return trimesh.Trimesh(vertices=verts, faces=faces, vertex_colors=np.repeat(rgba, 3, axis=0), process=False)
