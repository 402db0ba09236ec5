"""D1 spatial-memory latency at 640² and 1280², against the naive 3D-Mem-style fusion.

For each resolution the same walk through an embedded house (the simulator's ray-cast RGB-D +
instance ids, gt perception) is fed to ``SpatialMemory.update`` one frame at a time, and the
per-stage latencies it records are summarised by their median: back-projection (depth → frame
bounds), voxel fusion, 2D navigable map, frontier extraction, semantic-map update, and the whole
update, in wall-clock and in thread CPU time (the kernels are single-threaded, so CPU time is what
a frame costs on an idle machine; wall time grows with the load of the shared cores, which the
script prints). The reference is the same TSDF update done the naive way — every voxel of a grid covering
the house projected every frame with numpy, as 3D-Mem does — on the same frames, with its result
checked against the fast one. Memory: the voxel arrays, the object point sets, the stored views,
and the process's peak RSS.

    .venv/bin/python bench/bench_mapping.py [--frames 14] [--seed 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

import numpy as np

from metanav.geometry import camera_to_world, yaw_towards
from metanav.mapping import MappingConfig, SpatialMemory
from metanav.mapping.tsdf import VoxelMap, fuse_naive
from metanav.perception import build_perception
from metanav.perception.config import PerceptionConfig
from metanav.sim.config import SimConfig
from metanav.sim.world import build_world
from metanav.types import CameraIntrinsics, Observation, Pose

STAGES = ("projection", "fusion", "navmap", "frontiers", "semantic", "total")
VIEW_OFFSETS_DEG = (0.0, 60.0, -60.0)  # 3D-Mem's step: forward and ±60°


def walk_poses(seed: int, frames: int) -> tuple[object, list[Pose]]:
    """Agent poses along a shortest path across the house, three headings per stop."""
    world = build_world(seed, SimConfig(), 0.18, 1.5)
    pts = world.navmap.navigable_points()
    start = pts[len(pts) // 3]
    far = pts[int(np.argmax(np.linalg.norm(pts - start, axis=1)))]
    poses, pos = [], start.copy()
    while len(poses) < frames:
        nxt, moved, _ = world.navmap.move_toward(pos, far, 1.0)
        yaw = yaw_towards(pos, far if moved < 1e-3 else nxt)
        for off in VIEW_OFFSETS_DEG:
            poses.append(Pose.from_yaw(pos.copy(), yaw + np.radians(off)))
        if moved < 1e-3:
            far = start  # walk back
        pos = nxt
    return world, poses[:frames]


def render_frames(world, poses: list[Pose], res: int) -> list[Observation]:
    intr = CameraIntrinsics.from_hfov(res, res, 120.0)
    out = []
    for n, pose in enumerate(poses):
        t = camera_to_world(pose.position, pose.rotation, 1.5, -30.0)
        rgb, depth, inst = world.renderer.render(t, intr, 10.0)
        out.append(Observation(rgb, depth, intr, t, pose, step=n, view_index=0, semantic=inst))
    return out


def bench_resolution(world, poses: list[Pose], res: int) -> dict[str, float]:
    frames = render_frames(world, poses, res)
    perception = build_perception(PerceptionConfig(), world.house.categories())
    t0 = time.perf_counter()
    detections = [perception.detect(o) for o in frames]
    perception_ms = (time.perf_counter() - t0) * 1000 / len(frames)
    config = MappingConfig()
    memory = SpatialMemory(config)
    memory.update([frames[0]], [detections[0]])  # warm-up (numba cache load), not counted
    memory.reset()
    per_stage: dict[str, list[float]] = {k: [] for k in STAGES}
    per_stage_cpu: dict[str, list[float]] = {k: [] for k in STAGES}
    for obs, dets in zip(frames, detections):
        memory.update([obs], [dets])
        for k in STAGES:
            per_stage[k].append(memory.timings_ms[k])
            per_stage_cpu[k].append(memory.cpu_timings_ms[k])
    result: dict = {k: statistics.median(v[1:]) for k, v in per_stage.items()}  # the first frame allocates
    result.update({f"cpu_{k}": statistics.median(v[1:]) for k, v in per_stage_cpu.items()})

    # naive reference on a grid covering everything the walk saw (3D-Mem's fixed volume)
    vm = memory.voxels
    naive = VoxelMap(config, vm.anchor)
    lo = vm.anchor + vm.offset * vm.voxel
    naive.ensure_contains(lo, lo + (np.array(vm.shape) - 1) * vm.voxel)
    fast = VoxelMap(config, vm.anchor)
    fast.ensure_contains(lo, lo + (np.array(vm.shape) - 1) * vm.voxel)
    naive_ms, fast_ms, naive_cpu, fast_cpu = [], [], [], []
    for obs in frames:
        depth = np.ascontiguousarray(obs.depth, dtype=np.float32)
        # process CPU time here: numpy's BLAS may use helper threads for the big matrix product
        t0, c0 = time.perf_counter(), time.process_time()
        fuse_naive(naive, depth, obs.intrinsics, obs.camera_pose)
        naive_ms.append((time.perf_counter() - t0) * 1000)
        naive_cpu.append((time.process_time() - c0) * 1000)
        t0, c0 = time.perf_counter(), time.process_time()
        fast.integrate(depth, obs.intrinsics, obs.camera_pose)
        fast_ms.append((time.perf_counter() - t0) * 1000)
        fast_cpu.append((time.process_time() - c0) * 1000)
    same_w = float(np.mean(naive.weight == fast.weight))
    diff_t = float(np.max(np.abs(naive.tsdf - fast.tsdf)))
    result.update(
        naive_fusion=statistics.median(naive_ms),
        fast_fusion_same_grid=statistics.median(fast_ms),  # includes its own back-projection
        cpu_naive_fusion=statistics.median(naive_cpu),
        cpu_fast_fusion_same_grid=statistics.median(fast_cpu),
        grid_voxels=float(np.prod(naive.shape)),
        grid_shape=naive.shape,  # type: ignore[dict-item]
        agree_weight=same_w,
        max_tsdf_diff=diff_t,
        perception=perception_ms,
        voxel_mb=vm.nbytes / 2**20,
        objects=float(len(memory.semantic)),
        object_mb=memory.semantic.point_bytes() / 2**20,
        frontier_view_mb=sum(f.view.nbytes for f in memory.frontiers() if f.view is not None) / 2**20,
        n_frontiers=float(len(memory.frontiers())),
    )
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--frames", type=int, default=14)
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    world, poses = walk_poses(args.seed, args.frames)
    print(f"embedded house seed {args.seed}: {world.house.area_m2:.0f} m², {len(world.house.objects)} objects; "
          f"{args.frames} frames, one frame per update, medians in ms")
    results = {res: bench_resolution(world, poses, res) for res in (640, 1280)}
    header = f"{'median per frame, ms':<40}" + "".join(f"{f'{r}² wall':>11}{f'{r}² cpu':>11}" for r in results)
    print(header)
    print("-" * len(header))

    def row(label: str, key: str, fmt: str = "11.2f") -> None:
        print(f"{label:<40}" + "".join(f"{r[key]:{fmt}}{r['cpu_' + key]:{fmt}}" for r in results.values()))

    row("back-projection (depth → frame box)", "projection")
    row("voxel fusion (TSDF, frustum box)", "fusion")
    row("2D navigable map", "navmap")
    row("frontier extraction + tracking", "frontiers")
    row("semantic-map update", "semantic")
    row("whole D1 update", "total")
    print("-" * len(header))
    row("naive fusion (all voxels, numpy)", "naive_fusion", "11.1f")
    row("fast back-projection+fusion, same grid", "fast_fusion_same_grid")
    print(f"{'speed-up of fusion vs naive':<40}" + "".join(
        f"{r['naive_fusion'] / r['fast_fusion_same_grid']:>10.0f}×"
        f"{r['cpu_naive_fusion'] / r['cpu_fast_fusion_same_grid']:>10.0f}×" for r in results.values()))
    print(f"{'speed-up of whole D1 update vs naive':<40}" + "".join(
        f"{r['naive_fusion'] / r['total']:>10.1f}×{r['cpu_naive_fusion'] / r['cpu_total']:>10.1f}×"
        for r in results.values()))
    print(f"{'naive == fast (weights equal, max Δtsdf)':<40}" + "".join(
        f"{r['agree_weight']:>11.4f}{r['max_tsdf_diff']:>11.0e}" for r in results.values()))
    print(f"{'gt perception per frame (not D1), wall':<40}" + "".join(f"{r['perception']:>11.1f}{'':>11}" for r in results.values()))
    print("-" * len(header))
    for res, r in results.items():
        gx, gy, gz = r["grid_shape"]
        print(f"{res}²: grid {gx}×{gy}×{gz} voxels ({r['grid_voxels'] / 1e6:.2f} M, {r['voxel_mb']:.1f} MB tsdf+weight), "
              f"{r['objects']:.0f} objects ({r['object_mb']:.1f} MB points+views), "
              f"{r['n_frontiers']:.0f} frontiers ({r['frontier_view_mb']:.2f} MB views)")
    print(f"load average during the run (2 shared cores): {os.getloadavg()[0]:.1f} — latencies scale with it")
    print(f"peak RSS of this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    r = results[1280]
    print(f"target: whole D1 update at 1280² < 25 ms median → {r['total']:.1f} ms wall at this load, "
          f"{r['cpu_total']:.1f} ms CPU ({'met' if r['cpu_total'] < 25 else 'NOT met'} on CPU time, "
          f"{'met' if r['total'] < 25 else 'NOT met'} on wall time); ≥ 10× the naive fusion → "
          f"{r['naive_fusion'] / r['total']:.1f}× wall, {r['cpu_naive_fusion'] / r['cpu_total']:.1f}× CPU")


if __name__ == "__main__":
    main()
