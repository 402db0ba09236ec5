"""D1 spatial memory: the three-state TSDF voxel map, frontier regions, the object-centric semantic
map M_sem and the 2D navigable map the planner plans on (paper §3.2).

Fed only by what a robot sees — :class:`~metanav.types.Observation` (RGB, depth, intrinsics, camera
pose) and :class:`~metanav.types.Detection` lists from a :mod:`metanav.perception` backend. It never
reads the simulator or the scene.

Public API (binding, see notes/interfaces.md)::

    from metanav.mapping import SpatialMemory
    memory = SpatialMemory(config.mapping)            # MappingConfig
    memory.update(observations, detections)           # one step: list[Observation], list[list[Detection]]
                                                      # (detections[i] belongs to observations[i])
    memory.frontiers() -> list[FrontierRegion]        # stable region_id across steps, .view = RGB (crop)
                                                      # that saw the region best, .approach_point navigable
    memory.objects() -> list[MapObject]               # fused objects, .description filled, .best_view crop
    memory.unknown_volume_m3() -> float               # |V_unk| over the fixed region (never increases)
    memory.navmap                                     # NavigableMap (2D, floor x–z, resolution = voxel)
        .plan_path(start, goal) -> list[np.ndarray] | None   # world points (y = floor), start..goal
        .path_length(start, goal) -> float | None            # metres along that path
        .distances_from(start, points) -> np.ndarray         # geodesic metres to many points (inf = none)
        .nearest_navigable(point) -> np.ndarray | None        # closest navigable world point
        .is_navigable(point) -> bool
        .explored / .obstacle / .inflated / .navigable       # (nx, nz) bool grids [i along x, k along z]
        .origin_xz, .resolution_m, .world_to_cell(p), .cell_to_world(i, k), .reachable_from(p)
    memory.snapshot() -> metanav.agent.base.MapSnapshot
    memory.timings_ms / .cpu_timings_ms -> dict[str, float]  # last update (wall / thread CPU): projection,
                                                      # fusion, frontiers,
                                                      # semantic, navmap, total (milliseconds)
    memory.describe_object(obj) -> str                # "a red chair (0.5×0.9×0.5 m, medium) near the
                                                      #  table and sofa"
    memory.frontier_context(region, radius_m=None) -> list[MapObject]  # objects near a frontier,
                                                      # nearest first (what lies around/behind it)
    memory.find_objects(category) -> list[MapObject]  # objects whose voted category matches
    memory.free_voxels() / occupied_voxels() / unknown_voxels()  # (N, 3) world voxel centres
    memory.reset()                                    # forget everything (the "no spatial memory" ablation)
    memory.unknown_history -> list[float]             # |V_unk| after each update
    memory.voxels                                     # the VoxelMap (state(), voxel_centers(), column_maps())
    memory.floor_y                                    # floor height of the storey the 2D maps slice
    memory.memory_bytes                               # voxels + object points/crops + frontier views

Everything heavy (numba kernels) is imported lazily, so ``import metanav.mapping`` (done by the
config module) stays cheap.
"""

from __future__ import annotations

from typing import Any

from metanav.mapping.config import MappingConfig

__all__ = ["MappingConfig", "NavigableMap", "SemanticMap", "SpatialMemory", "VoxelMap"]

_LAZY = {
    "SpatialMemory": "metanav.mapping.memory",
    "NavigableMap": "metanav.mapping.navmap",
    "VoxelMap": "metanav.mapping.tsdf",
    "SemanticMap": "metanav.mapping.semantic_map",
}


def __getattr__(name: str) -> Any:
    """Import the heavy classes on first use (PEP 562)."""
    module_name = _LAZY.get(name)
    if module_name is None:
        raise AttributeError(f"module 'metanav.mapping' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(module_name), name)
