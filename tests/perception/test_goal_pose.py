"""The goal camera relocalised by PnP against keyframes, and the object on its central ray."""

from __future__ import annotations

import numpy as np
import pytest

from metanav.config import load_config
from metanav.envs.config import check_sensor
from metanav.geometry import camera_to_world, quat_from_yaw
from metanav.mapping.keyframes import KeyframeMemory
from metanav.perception.goal_pose import GoalPoseEstimator, _ray_hits_box
from metanav.sim.episodes import _Goals
from metanav.sim.goals import render_image_goal
from metanav.sim.world import world_for_config
from metanav.types import CameraIntrinsics, MapObject, Observation, Pose

DEV_SEED = 1000  # development seed family (never a report seed)


def _obs(world, config, position: np.ndarray, yaw: float, step: int = 0) -> Observation:
    s = config.sensor
    k = check_sensor(s)
    t = camera_to_world(position, quat_from_yaw(yaw), float(s.height_m), float(s.tilt_deg))
    rgb, depth, _ = world.renderer.render(t, k, float(s.max_depth_m))
    return Observation(rgb=rgb, depth=depth, intrinsics=k, camera_pose=t, agent_pose=Pose.from_yaw(position, yaw), step=step)


def _map_objects(world) -> list[MapObject]:
    """Ground-truth boxes as map objects (the map's own boxes are what the agent uses)."""
    return [
        MapObject(o.instance_id, o.category, 0.9, np.asarray(o.position, float), np.asarray(o.aabb.lo, float), np.asarray(o.aabb.hi, float))
        for o in world.house.objects
    ]


@pytest.fixture(scope="module")
def house():
    config = load_config("fast")
    world = world_for_config(DEV_SEED, config)
    goals = _Goals(world, config)
    cases = []
    for objs in goals.valid().values():
        for obj in objs:
            cams = goals.image_goals(obj)
            if cams:
                cases.append((obj, cams[0]))
    return config, world, cases


def _keyframes_around(world, config, cam, rng) -> KeyframeMemory:
    """Keyframes an agent walking near the goal camera would take (never the goal camera's own view)."""
    memory = KeyframeMemory()
    pts = world.navmap.navigable_points()
    near = pts[np.linalg.norm(pts[:, [0, 2]] - np.asarray(cam.position)[[0, 2]], axis=1) < 1.5]
    for i, p in enumerate(near[rng.permutation(len(near))[:6]]):
        for dyaw in (-1.0, 0.0, 1.0):
            memory.add(_obs(world, config, p, float(rng.uniform(-np.pi, np.pi)) + dyaw, step=i))
    return memory


def test_the_goal_camera_is_relocalised_and_names_the_goal_instance(house) -> None:
    """Keyframes from navigable points near the goal camera (agent height and tilt, random headings):
    for most goals the pose is found near the true camera, and whenever one is found the central ray
    names the goal instance, not a neighbour or a same-category twin."""
    config, world, cases = house
    rng = np.random.default_rng(0)
    objects = _map_objects(world)
    found, right, close = 0, 0, 0
    for obj, cam in cases[:16]:
        memory = _keyframes_around(world, config, cam, rng)
        goal, _ = render_image_goal(world, cam)
        est = GoalPoseEstimator()
        est.set_goal(goal, CameraIntrinsics.from_hfov(cam.width, cam.height, cam.hfov_deg))
        pose = est.match(memory)
        if pose is None:
            continue
        found += 1
        close += float(np.linalg.norm(pose.position - np.asarray(cam.position))) < 0.5
        right += est.object_on_ray(objects) == obj.instance_id
    print(f"relocalised {found} of 16, named the goal {right}, within 0.5 m {close}")
    # a broken matcher or ray finds nothing or names neighbours; 9 of 16 found (8 right) when written
    assert found >= 6, f"the goal camera was relocalised for only {found} of 16 goals"
    assert right >= 0.8 * found, f"the ray named the goal instance for {right} of {found} poses"
    assert close >= 0.8 * found, f"{found - close} of {found} poses were more than 0.5 m off"


def test_a_picture_of_somewhere_else_gives_no_pose(house) -> None:
    """Keyframes of one place, the goal picture of another room, or of noise: nothing is trusted."""
    config, world, cases = house
    rng = np.random.default_rng(1)
    (_, cam_a), (_, cam_b) = cases[0], next(
        (o, c) for o, c in cases[1:] if np.linalg.norm(np.asarray(c.position) - np.asarray(cases[0][1].position)) > 6.0
    )
    memory = _keyframes_around(world, config, cam_a, rng)
    est = GoalPoseEstimator()
    k = CameraIntrinsics.from_hfov(cam_b.width, cam_b.height, cam_b.hfov_deg)
    est.set_goal(render_image_goal(world, cam_b)[0], k)
    assert est.match(memory) is None
    noise = np.random.default_rng(2).integers(0, 255, (cam_b.height, cam_b.width, 3)).astype(np.uint8)
    est.set_goal(noise, k)
    assert est.match(memory) is None and est.object_on_ray(_map_objects(world)) is None


def test_the_ray_names_the_small_object_it_aims_at_not_the_table_under_it() -> None:
    est = GoalPoseEstimator()
    from metanav.perception.goal_pose import GoalPose

    est.best = GoalPose(np.array([0.0, 1.2, 0.0]), np.array([0.0, -0.2, 1.0]) / np.linalg.norm([0.0, -0.2, 1.0]), 30, 0)
    vase_c = np.array([0.0, 1.2 - 0.4, 2.0])
    table = MapObject(1, "table", 0.9, np.array([0.0, 0.4, 2.0]), np.array([-0.8, 0.0, 1.4]), np.array([0.8, 0.8, 2.6]))
    vase = MapObject(2, "vase", 0.9, vase_c, vase_c - 0.1, vase_c + 0.1)
    behind = MapObject(3, "vase", 0.9, np.array([0.0, 1.2, -2.0]), np.array([-0.1, 1.1, -2.1]), np.array([0.1, 1.3, -1.9]))
    assert est.object_on_ray([table, vase, behind]) == 2
    assert est.object_on_ray([behind]) is None  # behind the camera
    assert _ray_hits_box(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([1.0, -1, -1]), np.array([2.0, 1, 1]), 5.0)
    assert not _ray_hits_box(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([6.0, -1, -1]), np.array([7.0, 1, 1]), 5.0)


def test_the_recognition_names_the_object_on_the_ray_first_and_records_the_pose(house) -> None:
    """GoalPictureRecognition end to end: keyframes are taken during an earlier (object) subtask, the
    image goal arrives later and is relocalised against them at once; the summary says so."""
    from metanav.agent.image_goal import GoalPictureRecognition
    from metanav.perception.config import PerceptionConfig
    from metanav.types import GoalType, Instruction

    config, world, cases = house
    rng = np.random.default_rng(0)
    objects = _map_objects(world)
    named, wrong = 0, 0
    for obj, cam in cases[:6]:
        recognition = GoalPictureRecognition(PerceptionConfig(), 120.0)
        recognition.start(Instruction(GoalType.OBJECT, "find a chair", category="chair"), [])
        for obs in _observations_around(world, config, cam, rng):
            assert recognition.update(objects, [obs]) is None  # no image goal yet: keyframes only
        goal = render_image_goal(world, cam)[0]
        k = CameraIntrinsics.from_hfov(cam.width, cam.height, cam.hfov_deg)
        failures: list[str] = []
        recognition.start(Instruction(GoalType.IMAGE, "Find the object shown in the image.", image=goal, image_intrinsics=k), failures)
        assert failures == []
        got = recognition.update(objects, [])
        summary = recognition.summary or {}
        if got is not None and summary.get("source") == "pose":
            named += got == obj.instance_id
            wrong += got != obj.instance_id
            assert summary["pose"]["inliers"] >= 12 and summary["accepted"] is True
    # 2 of 6 named (none wrong) when written; without keyframes from the earlier subtask it is 0
    assert named >= 1, "the relocalised ray named none of 6 image goals"
    assert wrong <= named, f"the ray named {wrong} wrong objects against {named} right ones"


def _observations_around(world, config, cam, rng) -> list:
    pts = world.navmap.navigable_points()
    near = pts[np.linalg.norm(pts[:, [0, 2]] - np.asarray(cam.position)[[0, 2]], axis=1) < 1.5]
    return [_obs(world, config, p, float(rng.uniform(-np.pi, np.pi)) + dyaw, step=i)
            for i, p in enumerate(near[rng.permutation(len(near))[:6]]) for dyaw in (-1.0, 0.0, 1.0)]
