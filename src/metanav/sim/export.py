"""Export a house as a standard mesh file (GLB by default) through trimesh.

GLB / glTF files get one node per object, named ``<category>_<instance id>`` (``chair_12``: the
instance id of the semantic sensor and of the episode records), beside one ``structure`` node for
floors, walls and ceilings, so a 3D viewer's outliner finds any object by name. Formats without a
scene graph (PLY, OBJ, STL, OFF) get the single coloured mesh.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from metanav.sim.config import SimConfig
from metanav.sim.house import House, generate_house
from metanav.sim.meshes import KIND_CEILING, SceneMesh, build_scene_mesh, to_trimesh

FORMATS = (".glb", ".gltf", ".ply", ".obj", ".stl", ".off")
SCENE_FORMATS = (".glb", ".gltf")  # the formats with named nodes
STRUCTURE_NODE = "structure"


def object_node_names(house: House) -> dict[int, str]:
    """Instance id → node name: ``structure`` for 0 (floors, walls, ceilings), ``<category>_<id>``
    for every object."""
    names = {0: STRUCTURE_NODE}
    names.update({obj.instance_id: f"{obj.category}_{obj.instance_id}" for obj in house.objects})
    return names


def named_scene(mesh: SceneMesh, house: House):  # -> trimesh.Scene (import kept local, as to_trimesh's)
    """A trimesh Scene with one named geometry node per object and one for the structure."""
    import trimesh

    names = object_node_names(house)
    scene = trimesh.Scene()
    for instance in np.unique(mesh.instance):
        name = names.get(int(instance), f"object_{int(instance)}")
        scene.add_geometry(to_trimesh(mesh.select(mesh.instance == instance)), node_name=name, geom_name=name)
    return scene


def export_scene(seed: int, sim: SimConfig, path: Path, ceiling: bool = True) -> tuple[Path, int]:
    """Write the house of ``seed``; returns (path, number of triangles)."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"unsupported mesh format {path.suffix!r}; use one of {', '.join(FORMATS)}")
    house = generate_house(seed, sim)
    mesh = build_scene_mesh(house)
    if not ceiling:
        mesh = mesh.select(mesh.kind != KIND_CEILING)
    path.parent.mkdir(parents=True, exist_ok=True)
    exported = named_scene(mesh, house) if path.suffix.lower() in SCENE_FORMATS else to_trimesh(mesh)
    exported.export(path)
    return path, mesh.num_triangles
