"""The three-state TSDF map against the true geometry of a ray-cast two-room scene."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from metanav.mapping import MappingConfig
from metanav.mapping.tsdf import FREE, OCCUPIED, UNKNOWN, VoxelMap, fuse_naive

START = np.array([1.2, 0.0, 2.0])


def _distance_to_mesh(mesh: o3d.geometry.TriangleMesh, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unsigned distance to the surface, signed distance: < 0 inside a solid) of world points."""
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    q = o3d.core.Tensor(points.astype(np.float32))
    return scene.compute_distance(q).numpy(), scene.compute_signed_distance(q).numpy()


def _project(vm: VoxelMap, intr, t_world_cam) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel (u, v) and camera z of every voxel centre of the grid (for the invalid-depth test)."""
    idx = np.argwhere(np.ones(vm.shape, dtype=bool))
    cam = (vm.array_to_world(idx) - t_world_cam[:3, 3]) @ t_world_cam[:3, :3]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.floor(intr.fx * cam[:, 0] / cam[:, 2] + intr.cx + 0.5)
        v = np.floor(intr.fy * cam[:, 1] / cam[:, 2] + intr.cy + 0.5)
    return u, v, cam[:, 2]


def test_fast_fusion_equals_naive_reference(two_rooms, small_intrinsics, walk):
    cfg = MappingConfig()
    fast, naive = VoxelMap(cfg, START), VoxelMap(cfg, START)
    for pos, yaw in walk[:3]:
        obs = two_rooms.observe(pos, yaw, small_intrinsics)
        b = fast.frame_bounds(obs.depth, small_intrinsics, obs.camera_pose)
        naive.ensure_contains(b[0], b[1])
        fast.ensure_contains(b[0], b[1])
        fast.integrate(obs.depth, small_intrinsics, obs.camera_pose, bounds=b)
        fuse_naive(naive, obs.depth, small_intrinsics, obs.camera_pose)
    assert fast.shape == naive.shape
    np.testing.assert_array_equal(fast.weight, naive.weight)
    np.testing.assert_allclose(fast.tsdf, naive.tsdf, atol=1e-5)
    assert fast.known_in_region == naive.known_in_region > 0


def test_states_agree_with_true_geometry(two_rooms, walked):
    """Precision/recall of occupied and free voxels against the mesh after the scripted walk."""
    vm = walked.memory.voxels
    state = vm.state()
    assert set(np.unique(state)) <= {FREE, OCCUPIED, UNKNOWN}
    occ = vm.array_to_world(np.argwhere(state == OCCUPIED))
    free = vm.array_to_world(np.argwhere(state == FREE))
    assert len(occ) > 1000 and len(free) > 10000
    d_occ, _ = _distance_to_mesh(two_rooms.mesh, occ)
    occ_precision = float((d_occ <= 1.5 * vm.voxel).mean())
    _, sd_free = _distance_to_mesh(two_rooms.mesh, free)
    free_precision = float((sd_free > 0).mean())  # outside every solid

    # recall: surface points the cameras actually saw → their voxel (or the one behind) is occupied;
    # points half-way along those rays → free.
    surf, mid = [], []
    for step_obs in walked.observations:
        for o in step_obs:
            k = o.intrinsics
            vv, uu = np.mgrid[0 : k.height : 4, 0 : k.width : 4]
            d = o.depth[vv, uu]
            ok = (d > 0.3) & (d < 4.5)
            cam = np.stack([(uu - k.cx) / k.fx * d, (vv - k.cy) / k.fy * d, d], -1)[ok]
            world = cam @ o.camera_pose[:3, :3].T + o.camera_pose[:3, 3]
            surf.append(world)
            mid.append(o.camera_pose[:3, 3] + 0.5 * (world - o.camera_pose[:3, 3]))
    surf, mid = np.vstack(surf), np.vstack(mid)
    occ_mask = state == OCCUPIED
    hits = 0
    g = vm.world_to_global(surf) - vm.offset
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            for dk in (-1, 0, 1):
                q = np.clip(g + [di, dj, dk], 0, np.array(vm.shape) - 1)
                hits = hits | occ_mask[q[:, 0], q[:, 1], q[:, 2]]
    occ_recall = float(np.mean(hits))
    gm = vm.world_to_global(mid) - vm.offset
    free_recall = float((state[gm[:, 0], gm[:, 1], gm[:, 2]] == FREE).mean())
    print(f"occupied precision {occ_precision:.3f} recall {occ_recall:.3f}; "
          f"free precision {free_precision:.3f} recall {free_recall:.3f}")
    assert occ_precision >= 0.97
    assert occ_recall >= 0.95
    assert free_precision >= 0.98
    assert free_recall >= 0.95


def test_unseen_space_stays_unknown(two_rooms, walked):
    vm = walked.memory.voxels
    state = vm.state()
    # behind the outer walls and below the floor slab nothing was ever seen
    for p in ([-1.0, 1.0, 2.0], [9.8, 1.0, 2.0], [3.0, 1.0, -1.0], [3.0, -0.6, 2.0]):
        g = vm.world_to_global(np.array(p)) - vm.offset
        if np.all(g >= 0) and np.all(g < vm.shape):
            assert state[tuple(g)] == UNKNOWN, p
    assert walked.memory.unknown_volume_m3() > 0


def test_unknown_volume_never_increases(walked):
    u = np.array(walked.unknown)
    assert np.all(np.diff(u) <= 1e-9), u
    assert u[-1] < u[0] - 20.0  # the walk reveals tens of m³


@pytest.mark.parametrize("bad", [0.0, np.nan, np.inf, -1.0, 50.0])
def test_invalid_depth_updates_nothing_along_its_rays(two_rooms, small_intrinsics, bad):
    cfg = MappingConfig()
    obs = two_rooms.observe(np.array([2.0, 0.0, 2.0]), -np.pi / 2, small_intrinsics)
    depth = obs.depth.copy()
    depth[40:90, 30:100] = bad  # a block of invalid returns
    full, holed = VoxelMap(cfg, START), VoxelMap(cfg, START)
    b = full.frame_bounds(obs.depth, small_intrinsics, obs.camera_pose)
    holed.ensure_contains(b[0], b[1])
    full.ensure_contains(b[0], b[1])
    full.integrate(obs.depth, small_intrinsics, obs.camera_pose)
    holed.integrate(depth, small_intrinsics, obs.camera_pose)
    u, v, z = _project(holed, small_intrinsics, obs.camera_pose)
    in_block = (z > 0) & (u >= 30) & (u < 100) & (v >= 40) & (v < 90)
    w_holed = holed.weight.reshape(-1)
    assert np.all(w_holed[in_block] == 0), "voxels seen only through invalid pixels were updated"
    np.testing.assert_array_equal(w_holed[~in_block], full.weight.reshape(-1)[~in_block])
    # an all-invalid frame leaves the map exactly as it was
    before_t, before_w = holed.tsdf.copy(), holed.weight.copy()
    holed.integrate(np.full_like(depth, bad), small_intrinsics, obs.camera_pose)
    np.testing.assert_array_equal(holed.weight, before_w)
    np.testing.assert_array_equal(holed.tsdf, before_t)


def test_grid_grows_without_knowing_the_house(two_rooms, small_intrinsics, walk):
    """A tiny initial grid grows to fit the walk and ends up with the same map as a large one."""
    small_cfg = MappingConfig(initial_half_extent_m=1.0, initial_height_min_m=0.0, initial_height_max_m=1.0)
    big_cfg = MappingConfig(initial_half_extent_m=12.0)
    small, big = VoxelMap(small_cfg, START), VoxelMap(big_cfg, START)
    shape0 = small.shape
    for pos, yaw in walk:
        obs = two_rooms.observe(pos, yaw, small_intrinsics)
        small.integrate(obs.depth, small_intrinsics, obs.camera_pose)
        big.integrate(obs.depth, small_intrinsics, obs.camera_pose)
    assert all(a > b for a, b in zip(small.shape, shape0))
    lo = np.maximum(small.offset, big.offset)
    hi = np.minimum(small.offset + small.shape, big.offset + big.shape)
    sa = tuple(slice(a, b) for a, b in zip(lo - small.offset, hi - small.offset))
    sb = tuple(slice(a, b) for a, b in zip(lo - big.offset, hi - big.offset))
    np.testing.assert_array_equal(small.weight[sa], big.weight[sb])
    assert small.weight.sum() == pytest.approx(big.weight.sum())  # nothing was lost outside
    assert small.known_in_region == big.known_in_region
