"""Rendering: analytic depth on planes, back-projection onto the mesh, instance ids, determinism."""

from __future__ import annotations

import math

import numpy as np
import open3d as o3d
import pytest

from metanav.geometry import camera_to_world, quat_from_yaw
from metanav.sim.config import SimConfig
from metanav.sim.goals import object_samples
from metanav.sim.house import House, Room, _walls
from metanav.sim.render import Renderer
from metanav.types import CameraIntrinsics


@pytest.fixture(scope="module")
def empty_room() -> tuple[House, Renderer]:
    """One 6 m × 5 m room, no furniture: every surface has a known plane."""
    cfg = SimConfig()
    rooms = [Room(0, "living room", "living room", 0.0, 0.0, 6.0, 5.0)]
    house = House(0, cfg, rooms, [], _walls(cfg, rooms, []), [])
    return house, Renderer(house)


def test_depth_on_the_floor_is_the_camera_height(empty_room):
    _, renderer = empty_room
    k = CameraIntrinsics.from_hfov(64, 48, 70.0)
    t = camera_to_world(np.array([3.0, 0.0, 2.5]), quat_from_yaw(0.4), 1.5, -90.0)
    _, depth, inst = renderer.render(t, k, 10.0)
    assert np.all(np.abs(depth - 1.5) < 0.01)  # z-depth of a plane facing the camera is constant
    assert np.all(inst == 0)


def test_depth_on_a_wall_is_the_distance_to_the_wall(empty_room):
    house, renderer = empty_room
    k = CameraIntrinsics.from_hfov(80, 60, 90.0)
    # yaw 0 faces -z: the wall at z = 0 (inner face at z = t/2) is 2.5 - t/2 ahead
    t = camera_to_world(np.array([3.0, 0.0, 2.5]), quat_from_yaw(0.0), 1.3, 0.0)
    _, depth, _ = renderer.render(t, k, 10.0)
    expected = 2.5 - house.config.wall_thickness_m / 2
    centre = depth[20:40, 20:60]  # rays that hit the wall (the rest see floor and ceiling)
    assert np.all(np.abs(centre - expected) < 0.01)
    # an oblique ray: its z-depth (not its length) is still the distance along the optical axis
    u = 75
    ray_len = expected * math.hypot(1.0, (u - k.cx) / k.fx)
    assert abs(depth[30, u] - expected) < 0.01 and ray_len > expected + 0.5


def test_max_range_reads_zero(empty_room):
    _, renderer = empty_room
    k = CameraIntrinsics.from_hfov(32, 32, 60.0)
    t = camera_to_world(np.array([3.0, 0.0, 2.5]), quat_from_yaw(0.0), 1.3, 0.0)
    _, depth, _ = renderer.render(t, k, 1.0)
    assert np.all(depth == 0.0)


def _back_project(depth: np.ndarray, k: CameraIntrinsics, t: np.ndarray) -> np.ndarray:
    v, u = np.nonzero(depth > 0)
    z = depth[v, u]
    cam = np.stack([(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z, np.ones_like(z)], axis=1)
    return (cam @ t.T)[:, :3]


def test_depth_pixels_back_project_onto_the_mesh(small_world):
    nav, renderer = small_world.navmap, small_world.renderer
    k = CameraIntrinsics.from_hfov(80, 80, 120.0)
    points = nav.navigable_points()
    scene = renderer.scene
    for i in range(3):
        p = points[(i * 7919) % len(points)]
        t = camera_to_world(p, quat_from_yaw(i * 2.1), 1.5, -30.0)
        _, depth, _ = renderer.render(t, k, 10.0)
        world = _back_project(depth, k, t)
        assert len(world) > 1000
        dist = scene.compute_distance(o3d.core.Tensor(world.astype(np.float32))).numpy()
        assert np.percentile(dist, 99.5) < 0.01 and dist.max() < 0.02


def test_instance_ids_match_projected_object_points(small_world):
    house, nav, renderer = small_world.house, small_world.navmap, small_world.renderer
    k = CameraIntrinsics.from_hfov(120, 120, 100.0)
    checked = 0
    for obj in house.objects[:40]:
        vp = nav.snap(obj.position + np.array([1.2, 0.0, 0.0]))
        yaw = math.atan2(-(obj.position[0] - vp[0]), -(obj.position[2] - vp[2]))
        t = camera_to_world(vp, quat_from_yaw(yaw), 1.5, -30.0)
        _, depth, inst = renderer.render(t, k, 10.0)
        pts = np.concatenate([object_samples(small_world, obj), obj.position[None, :]])
        cam = (np.linalg.inv(t) @ np.c_[pts, np.ones(len(pts))].T).T[:, :3]
        for x, y, z in cam:
            if z <= 0.1:
                continue
            u, v = round(k.fx * x / z + k.cx), round(k.fy * y / z + k.cy)
            if 2 <= u < k.width - 2 and 2 <= v < k.height - 2 and abs(depth[v, u] - z) < 0.005:
                assert inst[v, u] == obj.instance_id  # a visible point of the object is labelled as it
                checked += 1
    assert checked >= 20


def test_same_pose_same_images_and_houses_differ(small_world, small_config):
    from metanav.sim.world import world_for_config

    k = CameraIntrinsics.from_hfov(48, 48, 120.0)
    p = small_world.navmap.navigable_points()[100]
    t = camera_to_world(p, quat_from_yaw(1.0), 1.5, -30.0)
    a = small_world.renderer.render(t, k, 10.0)
    b = Renderer(small_world.house).render(t, k, 10.0)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    other = world_for_config(4, small_config)
    c = other.renderer.render(t, k, 10.0)
    assert not np.array_equal(a[0], c[0])


def test_bad_camera_input(empty_room):
    _, renderer = empty_room
    for w, h in ((0, 10), (10, -1)):
        with pytest.raises(ValueError, match="image size"):
            CameraIntrinsics.from_hfov(w, h, 90.0)
    for hfov in (0.0, 180.0, -5.0, 200.0):
        with pytest.raises(ValueError, match="HFOV"):
            CameraIntrinsics.from_hfov(32, 32, hfov)
    k = CameraIntrinsics.from_hfov(8, 8, 90.0)
    with pytest.raises(ValueError, match="rotation"):
        renderer.render(np.diag([2.0, 1.0, 1.0, 1.0]), k, 10.0)
    with pytest.raises(ValueError, match="max_depth"):
        renderer.render(np.eye(4), k, 0.0)
