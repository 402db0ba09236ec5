"""SpatialMemory: D1 as one object the agent updates every step (see :mod:`metanav.mapping`)."""

from __future__ import annotations

import time

import numpy as np

from metanav.agent.base import MapSnapshot
from metanav.mapping.config import MappingConfig
from metanav.mapping.frontiers import FrontierTracker
from metanav.mapping.navmap import NavigableMap
from metanav.mapping.semantic_map import SemanticMap
from metanav.mapping.tsdf import FREE, OCCUPIED, UNKNOWN, VoxelMap
from metanav.types import Detection, FrontierRegion, MapObject, Observation


def _check_inputs(observations: list[Observation], detections: list[list[Detection]] | None) -> list[list[Detection]]:
    """Reject malformed steps before anything is fused (a half-applied step would corrupt the map)."""
    if not isinstance(observations, (list, tuple)) or not observations:
        raise ValueError("update() needs a non-empty list of Observation")
    for n, obs in enumerate(observations):
        if not isinstance(obs, Observation):
            raise TypeError(f"observations[{n}] is {type(obs).__name__}, not Observation")
        try:
            obs.validate()
        except ValueError as exc:
            raise ValueError(f"observations[{n}]: {exc}") from exc
        if not np.issubdtype(obs.depth.dtype, np.number):
            raise TypeError(f"observations[{n}]: depth must be numeric, got {obs.depth.dtype}")
        if obs.rgb.dtype != np.uint8:
            raise TypeError(f"observations[{n}]: rgb must be uint8, got {obs.rgb.dtype}")
    if detections is None:
        return [[] for _ in observations]
    if len(detections) != len(observations):
        raise ValueError(f"got {len(detections)} detection lists for {len(observations)} observations")
    for n, (obs, dets) in enumerate(zip(observations, detections)):
        for det in dets:
            if det.mask.shape != obs.depth.shape:
                raise ValueError(
                    f"detections[{n}]: mask {det.mask.shape} does not match the image {obs.depth.shape}"
                )
    return [list(d) for d in detections]


STAGES = ("projection", "fusion", "navmap", "frontiers", "semantic")


class _Clock:
    """Wall and thread-CPU time between marks. CPU time is what a stage costs on an idle machine
    (the kernels are single-threaded), so it stays meaningful when the cores are shared."""

    def __init__(self) -> None:
        self.wall = [time.perf_counter()]
        self.cpu = [time.thread_time()]

    def mark(self) -> None:
        self.wall.append(time.perf_counter())
        self.cpu.append(time.thread_time())

    def stages(self, names: tuple[str, ...]) -> tuple[dict[str, float], dict[str, float]]:
        self.mark()
        out = []
        for ticks in (self.wall, self.cpu):
            d = {name: (ticks[i + 2] - ticks[i + 1]) * 1000.0 for i, name in enumerate(names)}
            d["total"] = (ticks[-1] - ticks[0]) * 1000.0
            out.append(d)
        return out[0], out[1]


class SpatialMemory:
    """The persistent map: TSDF voxels, frontier regions, M_sem and the 2D navigable map."""

    def __init__(self, config: MappingConfig | None = None) -> None:
        self.config = config if config is not None else MappingConfig()
        self.timings_ms: dict[str, float] = {}  # last update, wall clock, per stage + total
        self.cpu_timings_ms: dict[str, float] = {}  # the same in thread CPU time (load-independent)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode, or the "no spatial memory" ablation)."""
        self.voxels: VoxelMap | None = None
        self.semantic = SemanticMap(self.config)
        self.tracker = FrontierTracker(self.config)
        self.floor_y = 0.0
        self.step = -1
        self.footprints: list[np.ndarray] = []
        self._navmap: NavigableMap | None = None
        self._unknown_history: list[float] = []

    # --- the step --------------------------------------------------------------------------------
    def update(self, observations: list[Observation], detections: list[list[Detection]] | None = None) -> None:
        """Fuse one step's views (and their detections, ``detections[i]`` for ``observations[i]``)."""
        dets = _check_inputs(observations, detections)
        clock = _Clock()
        agent = observations[0].agent_pose.position
        if self.voxels is None:
            self.floor_y = float(agent[1])
            self.voxels = VoxelMap(self.config, np.array([agent[0], self.floor_y, agent[2]]))
        self.step = int(observations[0].step)
        self.footprints.append(np.asarray(agent, dtype=np.float64).copy())
        vm = self.voxels
        self._follow_storey(float(agent[1]))

        clock.mark()
        depths = [np.ascontiguousarray(o.depth, dtype=np.float32) for o in observations]
        bounds = [vm.frame_bounds(d, o.intrinsics, o.camera_pose) for d, o in zip(depths, observations)]
        clock.mark()
        for d, o, b in zip(depths, observations, bounds):
            vm.integrate(d, o.intrinsics, o.camera_pose, bounds=b)
        clock.mark()
        cfg = self.config
        explored, obstacle, frontier_count = vm.column_maps(
            cfg.obstacle_min_height_m, cfg.agent_height_m, cfg.frontier_band_height_m, self.floor_y - vm.anchor[1]
        )
        origin = vm.anchor + vm.offset * vm.voxel
        feet = [p for p in self.footprints if abs(p[1] - self.floor_y) < cfg.storey_change_m]
        self._navmap = NavigableMap(
            explored, obstacle, (origin[0], origin[2]), vm.voxel, self.floor_y, cfg.agent_radius_m, feet
        )
        clock.mark()
        self.tracker.update(
            frontier_count, self._navmap, (int(vm.offset[0]), int(vm.offset[2])), agent, list(observations), self.step
        )
        clock.mark()
        self.semantic.update(list(observations), dets)
        clock.mark()
        self._unknown_history.append(vm.unknown_volume_m3())
        self.timings_ms, self.cpu_timings_ms = clock.stages(STAGES)

    def _follow_storey(self, agent_y: float) -> None:
        """Build the 2D maps for the storey the agent is on. The voxel map is one 3D grid for the
        whole building; only the floor the 2D maps slice at moves (snapped to the voxel grid): at
        once after a climb of more than ``storey_change_m`` (frontier tracking then restarts:
        regions of two storeys are not comparable), and to settle on the exact level once the agent
        stands still in height more than half a voxel off it (the end of a staircase)."""
        vm = self.voxels
        assert vm is not None
        diff = abs(agent_y - self.floor_y)
        heights = [p[1] for p in self.footprints[-2:]]
        level = len(heights) == 2 and abs(heights[0] - heights[1]) < 0.02
        if diff > self.config.storey_change_m:
            self.tracker.tracked = []
        elif not (diff > 0.5 * vm.voxel and level):
            return
        self.floor_y = float(vm.anchor[1] + round((agent_y - vm.anchor[1]) / vm.voxel) * vm.voxel)

    # --- reading the map -------------------------------------------------------------------------
    def _require(self) -> VoxelMap:
        if self.voxels is None:
            raise RuntimeError("the map is empty: call update() with the first observations first")
        return self.voxels

    @property
    def navmap(self) -> NavigableMap:
        """The 2D navigable / obstacle / explored map of the last update."""
        self._require()
        assert self._navmap is not None
        return self._navmap

    def frontiers(self) -> list[FrontierRegion]:
        return self.tracker.regions()

    def objects(self) -> list[MapObject]:
        return self.semantic.objects()

    def find_objects(self, category: str) -> list[MapObject]:
        """Objects whose voted category is ``category`` (case-insensitive), most detected first."""
        want = category.strip().lower()
        found = [o for o in self.objects() if o.category.lower() == want]
        return sorted(found, key=lambda o: -o.num_detections)

    def describe_object(self, obj: MapObject) -> str:
        """Category, colour, size and room context ("near the bed and nightstand")."""
        return self.semantic.describe(obj)

    def frontier_context(self, region: FrontierRegion, radius_m: float | None = None) -> list[MapObject]:
        """What the map knows around a frontier: objects within ``radius_m`` (floor distance, default
        ``neighbour_radius_m``) of the region's centroid or of its extent, nearest first. The
        region's own ``view`` is the image that looked at it."""
        radius = self.config.neighbour_radius_m if radius_m is None else float(radius_m)
        objects = self.objects()
        if not objects:
            return []
        lo, hi = region.extent_min[[0, 2]], region.extent_max[[0, 2]]
        c = self.semantic.floor_centroids()
        gap = np.linalg.norm(np.maximum(np.maximum(lo - c, c - hi), 0.0), axis=1)
        near = np.nonzero(gap <= radius)[0]
        dist = np.linalg.norm(c[near] - region.centroid[[0, 2]], axis=1)
        return [objects[i] for i in near[np.argsort(dist, kind="stable")]]

    def unknown_volume_m3(self) -> float:
        """|V_unk| over the fixed region around the first pose (m³); never increases."""
        if self.voxels is None:
            cfg = self.config
            return (2 * cfg.unknown_region_half_extent_m) ** 2 * (cfg.unknown_region_height_m + cfg.unknown_region_below_m)
        return self.voxels.unknown_volume_m3()

    @property
    def unknown_history(self) -> list[float]:
        """|V_unk| after each update (feeds stagnation detection and pictures)."""
        return list(self._unknown_history)

    def free_voxels(self) -> np.ndarray:
        return self._require().voxel_centers(FREE)

    def occupied_voxels(self) -> np.ndarray:
        return self._require().voxel_centers(OCCUPIED)

    def unknown_voxels(self) -> np.ndarray:
        """Unknown voxels of the allocated grid (the region beyond it is unknown too)."""
        return self._require().voxel_centers(UNKNOWN)

    def snapshot(self) -> MapSnapshot:
        """Frontiers, objects and the 2D map (rows = z, cols = x; −1 unexplored, 0 free, 1 obstacle)."""
        if self.voxels is None:
            return MapSnapshot(frontiers=[], objects=[], resolution_m=self.config.voxel_size_m)
        nav = self.navmap
        return MapSnapshot(
            frontiers=self.frontiers(),
            objects=self.objects(),
            occupancy=nav.occupancy_image(),
            origin_xz=nav.origin_xz,
            resolution_m=nav.resolution_m,
        )

    @property
    def memory_bytes(self) -> int:
        """Bytes the map holds: voxel arrays, object points and crops, frontier views."""
        voxels = 0 if self.voxels is None else self.voxels.nbytes
        views = sum(f.view.nbytes for f in self.frontiers() if f.view is not None)
        return voxels + self.semantic.point_bytes() + views
