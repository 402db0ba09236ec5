"""Settings of the habitat-sim environment (``habitat.*`` in the config; used only with ``eval.env=habitat``).

The camera itself comes from ``sensor.*`` (shared with the embedded environment), so ``--preset
paper`` gives habitat-sim the paper's 1280×1280, 120°, 1.5 m, −30° camera too.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class HabitatConfig:
    # Folder holding HM3D: either habitat's ``data/scene_datasets`` (with ``hm3d/`` inside) or the
    # ``hm3d`` folder itself (with ``train/`` and ``val/``). Empty: an error when a scene is loaded.
    scenes_dir: str = ""
    # ``hm3d_annotated_basis.scene_dataset_config.json``; empty: found above the scene automatically.
    # It is what makes habitat-sim load the semantic annotations (needed for ``perception.backend=gt``).
    scene_dataset_config: str = ""
    # Semantic sensor: auto = when the scene has ``.semantic.glb`` + ``.semantic.txt`` and a dataset
    # config (HM3D's annotated scenes); on = required (error otherwise); off = never (YOLO-World runs).
    semantic: str = "auto"  # auto | on | off
    gpu_device_id: int = 0  # CUDA device habitat-sim renders on
    # HM3D ships navmeshes baked for the standard 0.18 m / 0.88 m agent, which is our default
    # (sensor.agent_radius_m); set this to re-bake for another radius (takes seconds per scene).
    recompute_navmesh: bool = False
    # A move target off the navmesh (e.g. a frontier centroid above furniture) is snapped to the
    # nearest navigable point within this horizontal distance; farther counts as blocked.
    max_snap_distance_m: float = 1.5
