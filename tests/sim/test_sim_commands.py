"""The scene pictures (used by ``metanav demo``) and the export-scene command."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import trimesh

from metanav.cli import main
from metanav.sim.demo_pictures import write_scene_pictures


def test_scene_pictures(tmp_path, small_config):
    files = write_scene_pictures(tmp_path / "scene", 2, small_config)
    names = {p.name for p in files}
    assert {"topdown_map.png", "views.png", "view0_rgb.png", "view0_depth.png", "view0_instances.png"} <= names
    assert all(p.is_file() and p.stat().st_size > 0 for p in files)
    size = (small_config.sensor.height, small_config.sensor.width, 3)
    assert iio.imread(tmp_path / "scene" / "view0_rgb.png").shape == size


def test_export_scene_glb(tmp_path):
    path = tmp_path / "house.glb"
    assert main(["export-scene", "--seed", "1", "--out", str(path), "sim.max_rooms=5"]) == 0
    scene = trimesh.load(path)
    geom = trimesh.util.concatenate(list(scene.geometry.values()))  # one node per object, one for the structure
    assert len(geom.faces) > 1000
    # face colours survive the round trip (walls, floors and objects keep their own colours)
    colors = geom.visual.vertex_colors[geom.faces[:, 0], :3]
    assert len(np.unique(colors, axis=0)) > 20
    assert main(["export-scene", "--seed", "1", "--out", str(tmp_path / "house.xyz")]) == 2  # clear error
