"""SpatialMemory as the agent uses it: the public API, bad input, invalid depth through update()."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from metanav.agent.base import MapSnapshot
from metanav.mapping import MappingConfig, SpatialMemory
from metanav.types import CameraIntrinsics, Detection


def test_snapshot_timings_and_reset(walked):
    memory = walked.memory
    assert set(memory.timings_ms) >= {"projection", "fusion", "frontiers", "semantic", "total"}
    assert all(v >= 0 for v in memory.timings_ms.values())
    snap = memory.snapshot()
    assert isinstance(snap, MapSnapshot)
    nav = memory.navmap
    assert snap.occupancy.shape == (nav.shape[1], nav.shape[0])  # rows = z, cols = x
    assert set(np.unique(snap.occupancy)) == {-1, 0, 1}
    assert snap.resolution_m == pytest.approx(0.1)
    # the start cell (x=1.2, z=2.0) reads explored in the picture's (row = z, col = x) layout
    col = int((1.2 - snap.origin_xz[0]) / snap.resolution_m)
    row = int((2.0 - snap.origin_xz[1]) / snap.resolution_m)
    assert snap.occupancy[row, col] == 0
    assert len(snap.frontiers) == len(memory.frontiers()) and len(snap.objects) == len(memory.objects())
    assert len(memory.occupied_voxels()) > 0 and len(memory.free_voxels()) > 0
    assert memory.memory_bytes > memory.voxels.nbytes > 0
    fresh = SpatialMemory(MappingConfig())
    region = fresh.unknown_volume_m3()
    assert region == pytest.approx(40.0 * 40.0 * 2.0)
    assert fresh.snapshot().frontiers == []
    with pytest.raises(RuntimeError, match="empty"):
        _ = fresh.navmap


def _obs(two_rooms, intr):
    return two_rooms.observe(np.array([2.0, 0.0, 2.0]), -np.pi / 2, intr)


def test_bad_input_is_rejected(two_rooms, small_intrinsics):
    memory = SpatialMemory(MappingConfig())
    with pytest.raises(ValueError, match="non-empty"):
        memory.update([])
    obs = _obs(two_rooms, small_intrinsics)
    wrong = dataclasses.replace(obs, depth=obs.depth[:-1])
    with pytest.raises(ValueError, match="depth must be"):
        memory.update([wrong])
    pose = obs.camera_pose.copy()
    pose[0, 3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        memory.update([dataclasses.replace(obs, camera_pose=pose)])
    other = CameraIntrinsics.from_hfov(96, 96, 120.0)
    with pytest.raises(ValueError, match="rgb must be"):
        memory.update([dataclasses.replace(obs, intrinsics=other)])
    with pytest.raises(ValueError, match="detection lists"):
        memory.update([obs], [[], []])
    with pytest.raises(ValueError, match="mask"):
        memory.update([obs], [[Detection("chair", 0.9, np.ones((4, 4), bool))]])
    with pytest.raises(TypeError, match="Observation"):
        memory.update(["not an observation"])
    assert memory.voxels is None  # nothing was fused by the rejected calls


def test_nan_and_zero_depth_leave_the_map_unchanged(two_rooms, small_intrinsics):
    obs = _obs(two_rooms, small_intrinsics)
    memory = SpatialMemory(MappingConfig())
    memory.update([obs])
    w0, t0, u0 = memory.voxels.weight.copy(), memory.voxels.tsdf.copy(), memory.unknown_volume_m3()
    for bad in (np.nan, 0.0):
        memory.update([dataclasses.replace(obs, depth=np.full_like(obs.depth, bad), step=1)])
        np.testing.assert_array_equal(memory.voxels.weight, w0)
        np.testing.assert_array_equal(memory.voxels.tsdf, t0)
        assert memory.unknown_volume_m3() == u0


def test_memory_is_config_driven(two_rooms, small_intrinsics):
    """Voxel size and range are settings: a coarser grid has fewer, bigger voxels."""
    obs = _obs(two_rooms, small_intrinsics)
    fine, coarse = SpatialMemory(MappingConfig()), SpatialMemory(MappingConfig(voxel_size_m=0.2, truncation_m=0.5))
    fine.update([obs])
    coarse.update([obs])
    assert coarse.voxels.weight.size < fine.voxels.weight.size / 6
    seen_fine = 40 * 40 * 2.0 - fine.unknown_volume_m3()
    seen_coarse = 40 * 40 * 2.0 - coarse.unknown_volume_m3()
    assert seen_coarse == pytest.approx(seen_fine, rel=0.35)
    short = SpatialMemory(MappingConfig(max_depth_m=2.0))
    short.update([obs])
    assert 40 * 40 * 2.0 - short.unknown_volume_m3() < seen_fine
    with pytest.raises(ValueError):
        SpatialMemory(MappingConfig(voxel_size_m=0.0)).update([obs])
