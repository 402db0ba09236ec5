"""The shared conventions: quaternion orders, yaw, camera axes and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from metanav.geometry import camera_to_world, matrix_to_quat, quat_to_matrix, yaw_towards
from metanav.types import CameraIntrinsics, Observation, Pose


def test_yaw_zero_faces_minus_z_and_turns_left_positive() -> None:
    pose = Pose.from_yaw([0, 0, 0], math.pi / 2)
    forward = pose.rotation_matrix() @ np.array([0, 0, -1.0])
    np.testing.assert_allclose(forward, [-1, 0, 0], atol=1e-9)
    assert pose.yaw == pytest.approx(math.pi / 2)
    assert yaw_towards([0, 0, 0], [-1, 0, 0]) == pytest.approx(math.pi / 2)


def test_quaternion_orders_agree() -> None:
    a = Pose.from_xyzw([1, 0, 2], [0, math.sin(0.3), 0, math.cos(0.3)])
    b = Pose.from_wxyz([1, 0, 2], [math.cos(0.3), 0, math.sin(0.3), 0])
    np.testing.assert_allclose(a.rotation, b.rotation)
    assert a.yaw == pytest.approx(0.6)
    np.testing.assert_allclose(matrix_to_quat(quat_to_matrix(a.rotation)), a.rotation, atol=1e-9)


def test_camera_looks_forward_and_down() -> None:
    t = camera_to_world(np.zeros(3), Pose.from_yaw([0, 0, 0], 0.0).rotation, 1.5, -30.0)
    optical_axis = t[:3, :3] @ np.array([0, 0, 1.0])
    np.testing.assert_allclose(optical_axis, [0, -0.5, -math.sqrt(3) / 2], atol=1e-9)
    np.testing.assert_allclose(t[:3, 3], [0, 1.5, 0])
    image_down = t[:3, :3] @ np.array([0, 1.0, 0])
    assert image_down[1] < 0  # image rows grow downward in the world


@pytest.mark.parametrize("hfov", [0.0, 180.0, -5.0, 200.0])
def test_bad_hfov_is_rejected(hfov: float) -> None:
    with pytest.raises(ValueError, match="HFOV"):
        CameraIntrinsics.from_hfov(64, 64, hfov)


@pytest.mark.parametrize("size", [(0, 10), (10, -1)])
def test_bad_image_size_is_rejected(size: tuple[int, int]) -> None:
    with pytest.raises(ValueError, match="image size"):
        CameraIntrinsics.from_hfov(size[0], size[1], 90.0)


def test_observation_validation_names_the_problem() -> None:
    k = CameraIntrinsics.from_hfov(8, 6, 90.0)
    pose = Pose.from_yaw([0, 0, 0], 0.0)
    good = Observation(np.zeros((6, 8, 3), np.uint8), np.zeros((6, 8), np.float32), k, np.eye(4), pose)
    good.validate()
    with pytest.raises(ValueError, match="depth"):
        Observation(good.rgb, np.zeros((5, 8), np.float32), k, np.eye(4), pose).validate()
    bad_pose = np.eye(4)
    bad_pose[0, 3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        Observation(good.rgb, good.depth, k, bad_pose, pose).validate()
    with pytest.raises(ValueError, match="non-finite"):
        Pose([0, np.inf, 0], [1, 0, 0, 0])
