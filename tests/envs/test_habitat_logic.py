"""The habitat-sim adapter's own logic, without habitat-sim: conventions, specs, paths, plumbing.

The camera and quaternion conventions are also checked on the real GOAT-Bench sample: the goal
object must project into the image-goal camera that photographed it, and view points must face it.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from metanav.benchmarks.common import read_json
from metanav.benchmarks.goat import load_goat
from metanav.config import load_config
from metanav.envs.config import SensorConfig
from metanav.envs.habitat import (
    HABITAT_INSTALL_HINT,
    HabitatEnv,
    camera_pose_of,
    camera_specs,
    clean_depth,
    finite_distance,
    habitat_camera_to_cv_pose,
    image_goal_camera_pose,
    image_goal_spec,
    make_instruction,
    rgb_of,
    semantic_table,
    sensor_world_rotation,
    view_yaw_offsets,
    view_yaws,
    walk_polyline,
)
from metanav.geometry import quat_from_yaw, yaw_towards
from metanav.types import CameraIntrinsics, GoalType, Pose

GOAT_FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "benchmarks" / "goat" / "val_tiny"


def test_paper_preset_gives_the_papers_camera() -> None:
    cfg = load_config("paper")
    color, depth, semantic = camera_specs(cfg.sensor, semantic=True)
    assert [s.kind for s in (color, depth, semantic)] == ["color", "depth", "semantic"]
    for spec in (color, depth, semantic):
        assert spec.resolution == (1280, 1280) and spec.hfov_deg == 120.0
        assert spec.position == (0.0, 1.5, 0.0)
        assert spec.orientation == pytest.approx((math.radians(-30.0), 0.0, 0.0))
    assert [s.kind for s in camera_specs(cfg.sensor, semantic=False)] == ["color", "depth"]
    wide = SensorConfig(width=640, height=480)
    assert camera_specs(wide, False)[0].resolution == (480, 640)  # habitat's (H, W) order
    with pytest.raises(ValueError, match="hfov"):
        camera_specs(SensorConfig(hfov_deg=180.0), False)


def test_view_yaws_like_3dmem() -> None:
    assert np.degrees(view_yaw_offsets(3, 60.0)).tolist() == pytest.approx([0, 60, -60])
    assert np.degrees(view_yaw_offsets(7, 40.0)).tolist() == pytest.approx([0, 40, -40, 80, -80, 120, -120])
    assert view_yaw_offsets(1, 60.0) == [0.0]
    s = SensorConfig()
    assert len(view_yaws(0.3, s, first=True)) == 7 and view_yaws(0.3, s, first=False)[0] == 0.3
    with pytest.raises(ValueError):
        view_yaw_offsets(0, 60.0)


@pytest.mark.parametrize("yaw_deg", [0.0, 37.0, -120.0, 180.0])
def test_habitat_camera_frame_matches_project_camera_pose(yaw_deg: float) -> None:
    """habitat's sensor (agent rotation · pitch, camera looking along −z) → OpenCV pose equals
    geometry.camera_to_world, which the embedded renderer and the map use."""
    sensor = SensorConfig(tilt_deg=-30.0, height_m=1.5)
    spec = camera_specs(sensor, False)[0]
    position = np.array([1.0, 0.2, -3.0])
    q = quat_from_yaw(math.radians(yaw_deg))
    habitat_rot = sensor_world_rotation(q, spec.orientation)
    ours = camera_pose_of(position, math.radians(yaw_deg), sensor)
    theirs = habitat_camera_to_cv_pose(position + np.array(spec.position), habitat_rot)
    np.testing.assert_allclose(ours, theirs, atol=1e-12)
    # a point straight ahead and 30 deg below the camera projects to the image centre
    forward = habitat_rot @ np.array([0.0, 0.0, -1.0])
    point = ours[:3, 3] + 2.0 * forward
    cam = np.linalg.inv(ours) @ np.append(point, 1.0)
    assert cam[2] == pytest.approx(2.0) and abs(cam[0]) < 1e-9 and abs(cam[1]) < 1e-9
    assert forward[1] == pytest.approx(-math.sin(math.radians(30.0)))  # looks down


def test_rgb_and_depth_cleaning() -> None:
    rgba = np.zeros((4, 5, 4), dtype=np.uint8)
    rgba[..., 1] = 7
    rgba[..., 3] = 255
    rgb = rgb_of(rgba)
    assert rgb.shape == (4, 5, 3) and rgb[0, 0].tolist() == [0, 7, 0]
    depth = np.array([[1.0, np.nan, np.inf], [11.0, -1.0, 9.9]], dtype=np.float32)[..., None]
    np.testing.assert_array_equal(clean_depth(depth, 10.0), np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 9.9]], np.float32))
    with pytest.raises(ValueError):
        rgb_of(np.zeros((4, 5)))


def test_walk_polyline_respects_the_step_length() -> None:
    path = [np.array([0.0, 0, 0]), np.array([0.6, 0, 0]), np.array([0.6, 0, -2.0])]
    pos, moved, direction = walk_polyline(path, 1.0)  # round the corner: 0.6 + 0.4
    np.testing.assert_allclose(pos, [0.6, 0, -0.4])
    assert moved == pytest.approx(1.0) and direction.tolist() == [0.0, 0.0, -1.0]
    pos, moved, _ = walk_polyline(path, 5.0)  # shorter than the budget: the end
    np.testing.assert_allclose(pos, [0.6, 0, -2.0])
    assert moved == pytest.approx(2.6)
    pos, moved, direction = walk_polyline([np.ones(3), np.ones(3)], 1.0)
    assert moved == 0.0 and direction is None


def test_instructions_never_carry_goal_positions() -> None:
    episode = load_goat(GOAT_FIXTURE / "content" / "FixtureScnA.json.gz")[0]
    obj = make_instruction(episode, 0)
    assert (obj.goal_type, obj.text, obj.category) == (GoalType.OBJECT, "Find the chair.", "chair")
    desc = make_instruction(episode, 1)
    assert desc.goal_type is GoalType.DESCRIPTION and desc.category is None and desc.text.startswith("bed.")
    with pytest.raises(ValueError, match="rendered goal image"):
        make_instruction(episode, 2)
    img = make_instruction(episode, 2, np.zeros((4, 4, 3), np.uint8))
    assert img.goal_type is GoalType.IMAGE and img.category is None and img.subtask_index == 2
    assert img.text == "Find the object shown in the image."  # the embedded environment's wording
    with pytest.raises(IndexError):
        make_instruction(episode, 99)


def test_image_goal_spec_and_pose() -> None:
    episode = load_goat(GOAT_FIXTURE / "content" / "FixtureScnA.json.gz")[0]
    cam = episode.subtasks[2].image_goal
    spec = image_goal_spec(cam)
    assert spec.resolution == (480, 640) and spec.hfov_deg == 104.0 and spec.position == (0.0, 0.0, 0.0)
    t = image_goal_camera_pose(cam)
    np.testing.assert_allclose(t[:3, 3], cam.position)


def _project(t_world_cam: np.ndarray, intr: CameraIntrinsics, point: np.ndarray) -> tuple[float, float, float]:
    p = np.linalg.inv(t_world_cam) @ np.append(point, 1.0)
    return intr.fx * p[0] / p[2] + intr.cx, intr.fy * p[1] / p[2] + intr.cy, p[2]


def test_real_image_goals_look_at_their_object(shared_benchmarks: Path) -> None:
    """xyzw→wxyz conversion + habitat→OpenCV camera frame, on the real files: the goal object's
    centre lies in front of the goal camera and inside its image, near the middle."""
    split = shared_benchmarks / "goat_bench" / "val_unseen"
    checked = 0
    offsets = []
    for ep in load_goat(split):
        for sub in ep.subtasks:
            if sub.goal_type is not GoalType.IMAGE:
                continue
            cam, goal = sub.image_goal, sub.goals[0]
            intr = CameraIntrinsics.from_hfov(cam.width, cam.height, cam.hfov_deg)
            u, v, z = _project(image_goal_camera_pose(cam), intr, goal.position)
            assert z > 0, "object behind its goal camera"
            assert 0 <= u < cam.width and 0 <= v < cam.height, (u, v)
            offsets.append(math.hypot(u - intr.cx, v - intr.cy) / cam.width)
            checked += 1
    assert checked == 76
    assert float(np.median(offsets)) < 0.1  # goal images are framed on the object


def test_real_view_points_face_their_object(shared_benchmarks: Path) -> None:
    """View-point rotations in the files are (x, y, z, w); converted, their yaw faces the object."""
    raw = read_json(shared_benchmarks / "goat_bench" / "val_unseen" / "content" / "DYehNKdT76V.json.gz")
    errors = []
    for instances in raw["goals"].values():
        for goal in instances:
            for vp in goal["view_points"]:
                state = vp["agent_state"]
                pose = Pose.from_xyzw(state["position"], state["rotation"])
                want = yaw_towards(pose.position, np.asarray(goal["position"]))
                errors.append(abs((pose.yaw - want + math.pi) % (2 * math.pi) - math.pi))
    assert len(errors) > 50
    assert math.degrees(float(np.median(errors))) < 10.0


def test_semantic_table_and_distances() -> None:
    assert semantic_table([(0, "wall"), (3, " chair "), (4, ""), (5, "bed")]) == {3: "chair", 5: "bed"}
    assert finite_distance(True, 3.5) == 3.5
    assert finite_distance(False, 3.5) == math.inf and finite_distance(True, float("nan")) == math.inf


@pytest.mark.skipif(importlib.util.find_spec("habitat_sim") is not None, reason="habitat-sim is installed")
def test_missing_habitat_sim_gives_the_install_command() -> None:
    with pytest.raises(ImportError) as info:
        HabitatEnv(load_config("paper"))
    assert "conda install habitat-sim" in str(info.value) and "-c aihabitat" in str(info.value)
    assert str(info.value) == HABITAT_INSTALL_HINT


def test_scene_resolution_layouts(tmp_path: Path) -> None:
    from metanav.envs.habitat_scenes import normalize_scene_id, resolve_scene

    hm3d = tmp_path / "data" / "scene_datasets" / "hm3d"
    scene = hm3d / "val" / "00843-DYehNKdT76V"
    scene.mkdir(parents=True)
    for name in ("DYehNKdT76V.basis.glb", "DYehNKdT76V.basis.navmesh"):
        (scene / name).write_bytes(b"")
    goat_id = "hm3d/val//00843-DYehNKdT76V/DYehNKdT76V.basis.glb"  # GOAT-Bench's spelling
    assert normalize_scene_id("./data/scene_datasets/" + goat_id) == "hm3d/val/00843-DYehNKdT76V/DYehNKdT76V.basis.glb"
    for root in (tmp_path / "data" / "scene_datasets", hm3d):  # either folder works
        paths = resolve_scene(goat_id, root)
        assert paths.glb == scene / "DYehNKdT76V.basis.glb" and paths.navmesh is not None
        assert not paths.has_semantics and paths.dataset_config is None
    # the downloader's per-split annotated config, and the semantic files
    (hm3d / "val" / "hm3d_annotated_val_basis.scene_dataset_config.json").write_text("{}")
    (hm3d / "hm3d_basis.scene_dataset_config.json").write_text("{}")
    for name in ("DYehNKdT76V.semantic.glb", "DYehNKdT76V.semantic.txt"):
        (scene / name).write_bytes(b"")
    paths = resolve_scene(goat_id, hm3d)
    assert paths.dataset_config == hm3d / "val" / "hm3d_annotated_val_basis.scene_dataset_config.json"
    assert paths.has_semantics
    with pytest.raises(FileNotFoundError, match="looked for"):
        resolve_scene("hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb", hm3d)
    with pytest.raises(FileNotFoundError, match="habitat.scenes_dir"):
        resolve_scene(goat_id, "")
