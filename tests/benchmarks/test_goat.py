"""GOAT-Bench loader: the real sample files and hand-written fixtures with the awkward cases."""

from __future__ import annotations

import copy
import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest

from metanav.benchmarks.common import goal_key, read_json, scene_basename
from metanav.benchmarks.errors import DatasetFormatError
from metanav.benchmarks.goat import load_goat, parse_goat_content
from metanav.types import GoalType

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "benchmarks" / "goat" / "val_tiny"
SCENE_A = FIXTURES / "content" / "FixtureScnA.json.gz"


def _raw_a() -> dict:
    return read_json(SCENE_A)


# --------------------------------------------------------------------------------------------------
# real sample (../shared/benchmarks)
# --------------------------------------------------------------------------------------------------


def test_real_sample_split_loads_every_episode(shared_benchmarks: Path) -> None:
    split = shared_benchmarks / "goat_bench" / "val_unseen"
    episodes = load_goat(split)
    assert len(episodes) == 30  # 3 scenes x 10 episodes
    assert {scene_basename(e.scene_id) for e in episodes} == {
        "DYehNKdT76V.basis.glb", "MHPLjHsuG27.basis.glb", "XB4GS9ShBRE.basis.glb"
    }
    # every task of the sample is kept (none has an over-long or empty description), in file order
    raw_tasks = 0
    for file in sorted((split / "content").glob("*.json.gz")):
        with gzip.open(file, "rt") as fh:
            raw = json.load(fh)
        raw_tasks += sum(len(ep["tasks"]) for ep in raw["episodes"])
        mine = [e for e in episodes if e.info["source"] == str(file)]
        for raw_ep, ep in zip(raw["episodes"], mine):
            assert [t[1] for t in raw_ep["tasks"]] == [s.goal_type.value for s in ep.subtasks]
            assert [t[0] for t in raw_ep["tasks"]] == [s.category for s in ep.subtasks]
    assert sum(len(e.subtasks) for e in episodes) == raw_tasks


def test_real_sample_first_episode_matches_the_file(shared_benchmarks: Path) -> None:
    file = shared_benchmarks / "goat_bench" / "val_unseen" / "content" / "DYehNKdT76V.json.gz"
    raw = read_json(file)
    ep = load_goat(file)[0]
    raw_ep = raw["episodes"][0]
    assert ep.episode_id == str(raw_ep["episode_id"]) and ep.scene_id == raw_ep["scene_id"]
    np.testing.assert_allclose(ep.start.position, raw_ep["start_position"])
    x, y, z, w = raw_ep["start_rotation"]  # the file's (x, y, z, w) became (w, x, y, z)
    q = np.array([w, x, y, z]) / np.linalg.norm([w, x, y, z])
    np.testing.assert_allclose(ep.start.rotation, q)
    # task 0: ["microwave", "description", "microwave_238"] -> the one instance, its lang_desc
    sub = ep.subtasks[0]
    key = goal_key(raw_ep["scene_id"], "microwave")
    assert key == "DYehNKdT76V.basis.glb_microwave" and key in raw["goals"]
    inst = next(g for g in raw["goals"][key] if g["object_id"] == "microwave_238")
    assert sub.goal_type is GoalType.DESCRIPTION and sub.target_object_id == "microwave_238"
    assert sub.description == inst["lang_desc"] and len(sub.goals) == 1
    np.testing.assert_allclose(
        np.stack(sub.goals[0].view_points), [v["agent_state"]["position"] for v in inst["view_points"]]
    )
    # task 1: object goal -> every microwave instance of the scene
    assert {g.object_id for g in ep.subtasks[1].goals} == {g["object_id"] for g in raw["goals"][key]}
    # task 2: ["microwave", "image", "microwave_238", 51] -> image_goals[51], rotation reordered
    img = ep.subtasks[2].image_goal
    raw_img = inst["image_goals"][51]
    np.testing.assert_allclose(img.position, raw_img["position"])
    x, y, z, w = raw_img["rotation"]
    np.testing.assert_allclose(img.rotation, np.array([w, x, y, z]) / np.linalg.norm([w, x, y, z]))
    assert img.hfov_deg == raw_img["hfov"] and (img.height, img.width) == tuple(raw_img["image_dimensions"])


# --------------------------------------------------------------------------------------------------
# fixtures
# --------------------------------------------------------------------------------------------------


def test_fixture_folder_reads_json_and_json_gz_in_name_order() -> None:
    episodes = load_goat(FIXTURES)
    assert [(scene_basename(e.scene_id), e.episode_id) for e in episodes] == [
        ("FixtureScnA.basis.glb", "0"), ("FixtureScnA.basis.glb", "1"), ("FixtureScnB.basis.glb", "0")
    ]
    assert load_goat(FIXTURES / "content")[2].subtasks[0].category == "toilet"  # the plain .json file
    assert len(load_goat(FIXTURES / "content" / "FixtureScnB.json")) == 1


def test_fixture_subtask_order_drops_and_goal_sets() -> None:
    ep = load_goat(SCENE_A)[0]
    # tasks 3 (sofa_5: 60 words) and 4 (bed_4: empty lang_desc) are dropped; 5 (sofa_6: exactly 55) stays
    assert [(s.goal_type.value, s.category) for s in ep.subtasks] == [
        ("object", "chair"), ("description", "bed"), ("image", "bed"), ("description", "sofa"),
        ("object", "armchair"), ("description", "chair"),
    ]
    assert ep.info["task_indices"] == [0, 1, 2, 5, 6, 7]
    assert [(d["task_index"], d["reason"]) for d in ep.info["dropped_subtasks"]] == [
        (3, "lang_desc longer than 55 words"), (4, "empty lang_desc")
    ]
    chair, desc, image, desc55, armchair, chair_desc = ep.subtasks
    # object goal: both chairs plus the child category armchair ("stool" has no goals: skipped)
    assert [g.object_id for g in chair.goals] == ["chair_1", "chair_2", "armchair_7"]
    assert [len(g.view_points) for g in chair.goals] == [2, 1, 1]
    np.testing.assert_allclose(chair.goals[0].view_points[1], [2.0, 0.1, 1.0])
    # the armchair object goal itself has no children
    assert [g.object_id for g in armchair.goals] == ["armchair_7"]
    # description goals: the one instance and its text
    assert desc.target_object_id == "bed_3" and [g.object_id for g in desc.goals] == ["bed_3"]
    assert desc.description == "bed. it is under the painting and left of the small lamp."
    assert len(desc55.description.split(" ")) == 55
    assert chair_desc.goals[0].object_id == "chair_2"
    # image goal index 1: hfov 104, image_dimensions [480, 640] = [height, width]
    cam = image.image_goal
    assert image.target_object_id == "bed_3" and image.goals[0].object_id == "bed_3"
    assert (cam.hfov_deg, cam.height, cam.width) == (104.0, 480, 640)
    np.testing.assert_allclose(cam.rotation, np.array([0.71, -0.1, 0.69, 0.1]) / np.linalg.norm([0.71, -0.1, 0.69, 0.1]))
    assert cam.frame_coverage == pytest.approx(0.2) and cam.object_coverage == pytest.approx(0.8)


def test_fixture_start_pose_from_xyzw() -> None:
    ep0, ep1 = load_goat(SCENE_A)
    assert math.degrees(ep0.start.yaw) == pytest.approx(90.0, abs=1e-3)
    assert math.degrees(ep1.start.yaw) == pytest.approx(-45.0, abs=1e-3)
    np.testing.assert_allclose(ep1.start.position, [1.0, 0.1, -1.0])
    # yaw 90 deg faces -x in Habitat's frame
    np.testing.assert_allclose(ep0.start.rotation_matrix() @ [0, 0, -1], [-1, 0, 0], atol=1e-6)
    assert ep0.info["scene_dataset_config"].endswith("hm3d_annotated_basis.scene_dataset_config.json")
    assert ep0.benchmark == "goat"


def test_missing_key_falls_back_to_object_category() -> None:
    raw = _raw_a()
    raw["goals"]["renamed_bed"] = raw["goals"].pop("FixtureScnA.basis.glb_bed")
    ep = parse_goat_content(raw, "renamed.json")[0]
    assert ep.subtasks[1].goals[0].object_id == "bed_3"


# --------------------------------------------------------------------------------------------------
# malformed files
# --------------------------------------------------------------------------------------------------


def _expect(raw: dict, episode: str | None, field: str) -> DatasetFormatError:
    with pytest.raises(DatasetFormatError) as info:
        parse_goat_content(raw, "broken.json.gz")
    err = info.value
    assert err.source == "broken.json.gz" and err.episode == episode and err.field == field, str(err)
    assert "broken.json.gz" in str(err) and field in str(err)
    return err


def test_malformed_start_rotation() -> None:
    raw = _raw_a()
    raw["episodes"][1]["start_rotation"] = [0.0, 1.0, 0.0]
    _expect(raw, "1", "episodes[1].start_rotation")


def test_malformed_missing_tasks_and_wrong_types() -> None:
    raw = _raw_a()
    del raw["episodes"][0]["tasks"]
    _expect(raw, "0", "episodes[0].tasks")
    raw = _raw_a()
    raw["episodes"][0]["start_position"][1] = "high"
    _expect(raw, "0", "episodes[0].start_position[1]")
    raw = _raw_a()
    raw["episodes"][0]["tasks"][0][1] = "point"
    _expect(raw, "0", "episodes[0].tasks[0][1]")


def test_malformed_goal_fields() -> None:
    raw = _raw_a()
    del raw["goals"]["FixtureScnA.basis.glb_bed"][0]["view_points"][1]["agent_state"]["position"]
    _expect(raw, None, "goals['FixtureScnA.basis.glb_bed'][0].view_points[1].agent_state.position")
    raw = _raw_a()
    raw["goals"]["FixtureScnA.basis.glb_bed"][0]["image_goals"][0]["hfov"] = None
    _expect(raw, None, "goals['FixtureScnA.basis.glb_bed'][0].image_goals[0].hfov")
    raw = _raw_a()
    del raw["goals"]
    _expect(raw, None, "goals")


def test_malformed_references() -> None:
    raw = _raw_a()
    raw["episodes"][0]["tasks"][2][3] = 7  # bed_3 has 2 image goals
    _expect(raw, "0", "episodes[0].tasks[2][3]")
    raw = _raw_a()
    raw["episodes"][0]["tasks"][1][2] = "bed_99"
    _expect(raw, "0", "episodes[0].tasks[1][2]")
    raw = _raw_a()
    raw["episodes"][0]["tasks"].append(["piano", "object", None])
    err = _expect(raw, "0", "episodes[0].tasks[8]")
    assert "FixtureScnA.basis.glb_piano" in str(err)
    raw = _raw_a()
    del raw["goals"]["FixtureScnA.basis.glb_chair"][1]["lang_desc"]
    _expect(raw, "0", "episodes[0].tasks[7]")


def test_not_json_and_missing_paths(tmp_path: Path) -> None:
    bad = tmp_path / "content" / "bad.json"
    bad.parent.mkdir()
    bad.write_text("{ not json")
    with pytest.raises(DatasetFormatError, match="bad.json: not valid JSON"):
        load_goat(tmp_path)
    with pytest.raises(FileNotFoundError, match="GOAT-Bench path not found"):
        load_goat(tmp_path / "nowhere")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match="no GOAT-Bench content files"):
        load_goat(empty)


def test_parse_does_not_mutate_input() -> None:
    raw = _raw_a()
    before = copy.deepcopy(raw)
    parse_goat_content(raw, "x")
    assert raw == before


def test_split_file_beside_content_stands_for_the_content(tmp_path: Path) -> None:
    import shutil

    split = tmp_path / "val_tiny"
    shutil.copytree(FIXTURES, split)
    (split / "val_tiny.json").write_text(json.dumps({"episodes": []}))
    assert len(load_goat(split / "val_tiny.json")) == 3


def test_episode_with_every_task_dropped_is_skipped_with_a_warning() -> None:
    from metanav.benchmarks.errors import DatasetWarning

    raw = _raw_a()
    raw["episodes"][1]["tasks"] = [["sofa", "description", "sofa_5"]]  # 60 words: dropped
    with pytest.warns(DatasetWarning, match="episode 1: every task dropped"):
        episodes = parse_goat_content(raw, "x.json")
    assert [e.episode_id for e in episodes] == ["0"]
    raw["episodes"][1]["tasks"] = []
    _expect(raw, "1", "episodes[1].tasks")
