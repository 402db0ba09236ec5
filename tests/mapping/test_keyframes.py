"""Keyframes: new places are kept, repeated ones are not, bad depth never becomes a 3D point."""

from __future__ import annotations

import numpy as np

from metanav.geometry import camera_to_world, quat_from_yaw
from metanav.mapping.keyframes import KeyframeConfig, KeyframeMemory
from metanav.types import CameraIntrinsics, Observation, Pose


def _view(position, yaw: float, depth_value: float = 2.0, seed: int = 0) -> Observation:
    k = CameraIntrinsics.from_hfov(160, 120, 90.0)
    rng = np.random.default_rng(seed)
    rgb = np.kron(rng.integers(0, 255, (15, 20, 3)), np.ones((8, 8, 1))).astype(np.uint8)
    depth = np.full((120, 160), depth_value, np.float32)
    t = camera_to_world(np.asarray(position, float), quat_from_yaw(yaw), 1.5, 0.0)
    return Observation(rgb=rgb, depth=depth, intrinsics=k, camera_pose=t, agent_pose=Pose.from_yaw(position, yaw))


def test_a_view_is_kept_once_and_lifted_with_its_depth() -> None:
    memory = KeyframeMemory()
    first = memory.add(_view([0, 0, 0], 0.0))
    assert first is not None and len(first.points) >= 20 and first.descriptors.dtype == np.uint8
    # every point lies 2 m in front of the camera along its axis (z-depth), at camera height ± the view's extent
    along = (first.points.astype(float) - first.position) @ first.forward
    assert np.allclose(along, 2.0, atol=1e-3)
    assert memory.add(_view([0.1, 0, 0], 0.1)) is None  # the same place and heading
    assert memory.add(_view([0.1, 0, 0], 1.2)) is not None  # turned: a new view
    assert memory.add(_view([2.0, 0, 0], 0.0)) is not None  # moved: a new view
    assert len(memory) == 3
    memory.reset()
    assert len(memory) == 0


def test_invalid_depth_never_becomes_a_point() -> None:
    memory = KeyframeMemory()
    obs = _view([0, 0, 0], 0.0)
    obs.depth[:, :80] = np.nan
    obs.depth[:60, 80:] = 0.0
    obs.depth[60:, 80:120] = np.inf
    kf = memory.add(obs)
    if kf is not None:  # what is left (the lower right 40×60 px) may still hold enough keypoints
        assert np.all(np.isfinite(kf.points))
        assert np.allclose((kf.points.astype(float) - kf.position) @ kf.forward, 2.0, atol=1e-3)
    all_bad = _view([5, 0, 0], 0.0, depth_value=np.nan)
    assert memory.add(all_bad) is None


def test_the_oldest_keyframes_go_beyond_the_limit() -> None:
    memory = KeyframeMemory(KeyframeConfig(max_keyframes=2))
    steps = []
    for i in range(3):
        obs = _view([2.0 * i, 0, 0], 0.0, seed=i)
        obs.step = i
        memory.add(obs)
        steps.append(i)
    assert [kf.step for kf in memory] == [1, 2]


def test_a_dropped_keyframe_frees_its_place() -> None:
    memory = KeyframeMemory(KeyframeConfig(max_keyframes=2))
    for i in range(3):
        memory.add(_view([2.0 * i, 0, 0], 0.0, seed=i))
    assert memory.add(_view([2.0, 0, 0], 0.0, seed=1)) is None  # still stored
    assert memory.add(_view([0.0, 0, 0], 0.0, seed=0)) is not None  # dropped: new again
