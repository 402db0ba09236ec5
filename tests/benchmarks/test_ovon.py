"""HM3D-OVON loader: split folders in both namings, content files, children categories, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from metanav.benchmarks.common import read_json
from metanav.benchmarks.errors import DatasetFormatError
from metanav.benchmarks.ovon import load_ovon, parse_ovon
from metanav.types import GoalType

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "benchmarks" / "ovon"
EASY_CONTENT = FIXTURES / "easy_hard" / "val_unseen_easy" / "content" / "FixtureScnA.json.gz"


def test_val_unseen_from_easy_and_hard_folders() -> None:
    episodes = load_ovon(FIXTURES / "easy_hard", split="val_unseen")
    assert [(e.episode_id, e.info["split"]) for e in episodes] == [
        ("easy-0", "val_unseen_easy"), ("easy-1", "val_unseen_easy"),
        ("hard-0", "val_unseen_hard"), ("hard-1", "val_unseen_hard"),
    ]
    # the hard part is a plain .json content file of another scene
    assert episodes[2].scene_id.endswith("FixtureScnB.basis.glb")
    assert [e.episode_id for e in load_ovon(FIXTURES / "easy_hard", split="val_unseen_hard")] == ["hard-0", "hard-1"]


def test_val_unseen_single_folder_and_keys_without_extension() -> None:
    by_root = load_ovon(FIXTURES / "single", split="val_unseen")
    by_folder = load_ovon(FIXTURES / "single" / "val_unseen")
    by_split_file = load_ovon(FIXTURES / "single" / "val_unseen" / "val_unseen.json.gz")
    for episodes in (by_root, by_folder, by_split_file):
        assert [e.episode_id for e in episodes] == ["u-0", "u-1"]
        assert episodes[0].info["split"] == "val_unseen"
        assert [g.object_id for g in episodes[0].subtasks[0].goals] == ["chair_12", "armchair_3"]


def test_episode_goals_children_and_pose() -> None:
    ep = load_ovon(EASY_CONTENT)[0]
    assert ep.benchmark == "ovon" and len(ep.subtasks) == 1
    sub = ep.subtasks[0]
    assert sub.goal_type is GoalType.OBJECT and sub.category == "chair"
    # chair instances + the child "armchair"; "dining chair" has no goals in this scene (skipped)
    assert [g.object_id for g in sub.goals] == ["chair_12", "armchair_3"]
    np.testing.assert_allclose(np.stack(sub.goals[0].view_points), [[1.0, 0.1, 2.0], [0.0, 0.1, 1.0]])
    assert math.degrees(ep.start.yaw) == pytest.approx(30.0, abs=1e-3)
    assert ep.info["geodesic_distance"] == 2.5 and ep.info["euclidean_distance"] == 2.2
    assert ep.info["children_categories"] == ["armchair", "dining chair"]
    ep1 = load_ovon(EASY_CONTENT)[1]
    assert ep1.subtasks[0].category == "kitchen cabinet"  # categories with spaces keep them in the key
    assert [g.object_id for g in ep1.subtasks[0].goals] == ["kitchen cabinet_40"]


def test_split_file_without_episodes_is_empty() -> None:
    assert parse_ovon({"episodes": [], "category_to_task_category_id": {}}, "split.json.gz") == []


def test_root_without_split_lists_the_present_ones() -> None:
    with pytest.raises(FileNotFoundError, match="val_unseen_easy, val_unseen_hard"):
        load_ovon(FIXTURES / "easy_hard")
    with pytest.raises(FileNotFoundError, match="split 'val_seen' not found"):
        load_ovon(FIXTURES / "easy_hard", split="val_seen")


def test_real_goat_sample_is_not_mistaken_for_ovon(shared_benchmarks: Path) -> None:
    file = shared_benchmarks / "goat_bench" / "val_unseen" / "content" / "DYehNKdT76V.json.gz"
    with pytest.raises(DatasetFormatError, match="goals_by_category.: missing"):
        load_ovon(file)


def _expect(raw: dict, episode: str | None, field: str) -> None:
    with pytest.raises(DatasetFormatError) as info:
        parse_ovon(raw, "ovon.json.gz")
    err = info.value
    assert (err.source, err.episode, err.field) == ("ovon.json.gz", episode, field), str(err)


def test_malformed_fields_name_file_episode_and_field() -> None:
    raw = read_json(EASY_CONTENT)
    del raw["episodes"][1]["object_category"]
    _expect(raw, "easy-1", "episodes[1].object_category")
    raw = read_json(EASY_CONTENT)
    raw["episodes"][0]["object_category"] = "piano"
    _expect(raw, "easy-0", "episodes[0].object_category")
    raw = read_json(EASY_CONTENT)
    raw["episodes"][0]["start_rotation"] = "north"
    _expect(raw, "easy-0", "episodes[0].start_rotation")
    raw = read_json(EASY_CONTENT)
    raw["episodes"][0]["info"]["geodesic_distance"] = "far"
    _expect(raw, "easy-0", "episodes[0].info.geodesic_distance")
    raw = read_json(EASY_CONTENT)
    raw["goals_by_category"]["FixtureScnA.basis.glb_chair"][0]["position"] = [1.0, 2.0]
    _expect(raw, None, "goals_by_category['FixtureScnA.basis.glb_chair'][0].position")
    raw = read_json(EASY_CONTENT)
    del raw["goals_by_category"]
    _expect(raw, None, "goals_by_category")


def test_path_ending_in_val_unseen_finds_the_easy_hard_parts() -> None:
    episodes = load_ovon(FIXTURES / "easy_hard" / "val_unseen")
    assert [e.info["split"] for e in episodes] == ["val_unseen_easy"] * 2 + ["val_unseen_hard"] * 2
    assert [e.episode_id for e in load_ovon(FIXTURES / "single")] == ["u-0", "u-1"]  # the only split there
