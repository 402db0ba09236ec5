"""A-EQA loader: OpenEQA + the 184-id subset, 3D-Mem's posed file (w, x, y, z), embedded extensions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from metanav.benchmarks.aeqa import hm3d_scene_id, load_aeqa, parse_aeqa
from metanav.benchmarks.common import read_json
from metanav.benchmarks.errors import DatasetFormatError
from metanav.types import GoalType

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "benchmarks"
POSED = FIXTURES / "aeqa" / "aeqa_questions-3.json"
OPENEQA = FIXTURES / "openeqa" / "open-eqa-v0.json"


def test_real_3dmem_file(shared_benchmarks: Path) -> None:
    file = shared_benchmarks / "aeqa" / "aeqa_questions-184.json"
    raw = read_json(file)
    episodes = load_aeqa(file)
    assert len(episodes) == 184 and len({e.scene_id for e in episodes}) == 57
    ep, item = episodes[0], raw[0]
    assert ep.episode_id == item["question_id"] and ep.benchmark == "eqa"
    assert ep.scene_id == "hm3d/val/00826-BFRyYbPCCPE/BFRyYbPCCPE.basis.glb"
    np.testing.assert_allclose(ep.start.position, item["position"])
    np.testing.assert_allclose(ep.start.rotation, np.array(item["rotation"]) / np.linalg.norm(item["rotation"]))
    # (w, x, y, z) = (cos(a/2), 0, sin(a/2), 0): a pure yaw
    w, _, y, _ = item["rotation"]
    assert ep.start.yaw == pytest.approx(2 * math.atan2(y, w))
    sub = ep.subtasks[0]
    assert sub.goal_type is GoalType.QUESTION and sub.question == item["question"] and sub.answer == item["answer"]
    assert sub.question_category == "object recognition" and ep.reference_path_length is None
    assert sum(1 for e in episodes if e.subtasks[0].extra_answers) == 35


def test_real_openeqa_subset_with_3dmem_poses(shared_benchmarks: Path) -> None:
    openeqa = shared_benchmarks / "openeqa" / "open-eqa-v0.json"
    posed = shared_benchmarks / "aeqa" / "aeqa_questions-184.json"
    episodes = load_aeqa(openeqa, poses=posed)  # the 184-id list beside it is picked up
    ids = read_json(shared_benchmarks / "openeqa" / "open-eqa-v0-184-questions.json")
    assert [e.episode_id for e in episodes] == ids
    direct = {e.episode_id: e for e in load_aeqa(posed)}
    for ep in episodes:
        other = direct[ep.episode_id]
        assert ep.scene_id == other.scene_id and ep.subtasks[0].answer == other.subtasks[0].answer
        np.testing.assert_allclose(ep.start.rotation, other.start.rotation)
    with pytest.raises(DatasetFormatError, match="missing start pose"):
        load_aeqa(openeqa)


def test_fixture_posed_file_and_embedded_extensions() -> None:
    a, b, c = load_aeqa(POSED)
    assert a.scene_id == "hm3d/val/00826-BFRyYbPCCPE/BFRyYbPCCPE.basis.glb"
    assert b.scene_id == "hm3d/train/00042-AbCdEfGhIjK/AbCdEfGhIjK.basis.glb"  # folders < 00800 are in train
    assert c.scene_id == "embedded/seed-00042" and c.reference_path_length == 7.5
    assert a.reference_path_length is None and b.reference_path_length is None
    assert b.subtasks[0].extra_answers == ["kitchen counter"] and b.subtasks[0].target_object_id == "57"
    assert b.subtasks[0].category == "key" and a.subtasks[0].category == ""
    assert math.degrees(c.start.yaw) == pytest.approx(-90.0, abs=1e-4)
    np.testing.assert_allclose(b.start.rotation, [1.0, 0.0, 0.0, 0.0])


def test_fixture_openeqa_subset_order_and_poses() -> None:
    episodes = load_aeqa(OPENEQA, poses=POSED)
    assert [e.episode_id for e in episodes] == ["q-0002", "q-0001"]  # the subset list's order
    assert episodes[0].scene_id == "hm3d/train/00042-AbCdEfGhIjK/AbCdEfGhIjK.basis.glb"
    by_folder = load_aeqa(FIXTURES / "openeqa", poses=POSED)
    assert [e.episode_id for e in by_folder] == ["q-0002", "q-0001"]
    only_one = load_aeqa(OPENEQA, subset=["q-0001"], poses=POSED)
    assert [e.episode_id for e in only_one] == ["q-0001"]
    lengths = load_aeqa(POSED, path_lengths={"q-0001": 3.25})
    assert lengths[0].reference_path_length == 3.25


def test_subset_ids_missing_from_file() -> None:
    with pytest.raises(DatasetFormatError, match="subset question ids not in the file") as info:
        load_aeqa(OPENEQA, subset=["q-0001", "q-nope"], poses=POSED)
    assert info.value.episode == "q-nope"


def test_hm3d_scene_id_rule() -> None:
    assert hm3d_scene_id("00799-ABCDEFGHIJK") == "hm3d/train/00799-ABCDEFGHIJK/ABCDEFGHIJK.basis.glb"
    assert hm3d_scene_id("00800-ABCDEFGHIJK") == "hm3d/val/00800-ABCDEFGHIJK/ABCDEFGHIJK.basis.glb"
    with pytest.raises(ValueError, match="not an HM3D scene folder"):
        hm3d_scene_id("hm3d-v0/000-hm3d-BFRyYbPCCPE")


def _expect(items: list, episode: str | None, field: str) -> None:
    with pytest.raises(DatasetFormatError) as info:
        parse_aeqa(items, "aeqa.json")
    err = info.value
    assert (err.source, err.episode, err.field) == ("aeqa.json", episode, field), str(err)


def test_malformed_items() -> None:
    items = read_json(POSED)
    items[1]["rotation"] = [1.0, 0.0, 0.0]
    _expect(items, "q-0002", "[1].rotation")
    items = read_json(POSED)
    del items[0]["answer"]
    _expect(items, "q-0001", "[0].answer")
    items = read_json(POSED)
    items[2]["reference_path_length"] = "long"
    _expect(items, "q-0003", "[2].reference_path_length")
    items = read_json(POSED)
    items[0]["extra_answers"] = "blue"
    _expect(items, "q-0001", "[0].extra_answers")
    items = read_json(POSED)
    items[2]["question_id"] = "q-0001"
    _expect(items, "q-0001", "question_id")
    with pytest.raises(DatasetFormatError, match="expected a list"):
        parse_aeqa({"questions": []}, "aeqa.json")  # type: ignore[arg-type]


def test_non_finite_reference_length_is_named() -> None:
    items = read_json(POSED)
    items[2]["reference_path_length"] = float("inf")
    with pytest.raises(DatasetFormatError, match="expected a finite number, got inf"):
        parse_aeqa(items, "aeqa.json")
