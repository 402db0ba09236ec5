"""Export a house as a standard mesh file (GLB by default) through trimesh."""

from __future__ import annotations

from pathlib import Path

from metanav.sim.config import SimConfig
from metanav.sim.house import generate_house
from metanav.sim.meshes import KIND_CEILING, build_scene_mesh, to_trimesh

FORMATS = (".glb", ".gltf", ".ply", ".obj", ".stl", ".off")


def export_scene(seed: int, sim: SimConfig, path: Path, ceiling: bool = True) -> tuple[Path, int]:
    """Write the house of ``seed``; returns (path, number of triangles)."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"unsupported mesh format {path.suffix!r}; use one of {', '.join(FORMATS)}")
    mesh = build_scene_mesh(generate_house(seed, sim))
    if not ceiling:
        mesh = mesh.select(mesh.kind != KIND_CEILING)
    path.parent.mkdir(parents=True, exist_ok=True)
    to_trimesh(mesh).export(path)
    return path, mesh.num_triangles
