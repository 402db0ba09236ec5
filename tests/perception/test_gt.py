"""Ground-truth perception (semantic sensor + category table) and the backend registry."""

from __future__ import annotations

import numpy as np
import pytest

from metanav.perception import available_backends, build_perception, register_backend
from metanav.perception.base import Perception
from metanav.perception.config import PerceptionConfig
from metanav.perception.gt import GroundTruthPerception
from metanav.types import CameraIntrinsics, Observation, Pose

TABLE = {1: "chair", 2: "table", 3: "wall", 4: "bed", 5: "lamp"}
# the benchmark vocabulary: more than this scene's table holds (confusions draw from it, not the table)
VOCAB = ["chair", "table", "bed", "lamp", "sofa", "toilet", "wall"]


def _obs(step: int = 0, view: int = 0) -> Observation:
    sem = np.zeros((64, 80), dtype=np.int32)
    sem[10:30, 5:25] = 1  # 400 px chair
    sem[35:60, 30:70] = 2  # 1000 px table
    sem[:, 75:] = 3  # a wall strip
    sem[0:3, 40:43] = 4  # 9 px: too small
    sem[40:50, 0:10] = 9  # an id without a category
    intr = CameraIntrinsics.from_hfov(80, 64, 90.0)
    return Observation(
        rgb=np.zeros((64, 80, 3), np.uint8), depth=np.ones((64, 80), np.float32), intrinsics=intr,
        camera_pose=np.eye(4), agent_pose=Pose.from_yaw([0, 0, 0], 0.0), step=step, view_index=view, semantic=sem,
    )


def test_clean_detections_match_the_instances():
    p = build_perception(PerceptionConfig(), TABLE)
    assert isinstance(p, Perception) and isinstance(p, GroundTruthPerception)
    dets = p.detect(_obs())
    by_cat = {d.category: d for d in dets}
    assert set(by_cat) == {"chair", "table"}  # wall ignored, tiny bed skipped, unknown id skipped
    assert by_cat["chair"].mask.sum() == 400 and by_cat["chair"].bbox == (5, 10, 25, 30)
    assert by_cat["table"].mask.shape == (64, 80) and by_cat["table"].mask.sum() == 1000
    assert all(d.confidence == pytest.approx(0.9) for d in dets)


def test_noise_is_deterministic_per_seed():
    cfg = PerceptionConfig(miss_rate=0.3, confusion_rate=0.3, confidence_jitter=0.1, seed=7, vocabulary=VOCAB)
    a = GroundTruthPerception(TABLE, cfg)
    b = GroundTruthPerception(TABLE, cfg)
    runs_a = [[(d.category, d.confidence) for d in a.detect(_obs(s, v))] for s in range(20) for v in range(3)]
    runs_b = [[(d.category, d.confidence) for d in b.detect(_obs(s, v))] for s in range(20) for v in range(3)]
    assert runs_a == runs_b
    c = GroundTruthPerception(TABLE, cfg, seed=8)
    runs_c = [[(d.category, d.confidence) for d in c.detect(_obs(s, v))] for s in range(20) for v in range(3)]
    assert runs_c != runs_a
    flat = [item for run in runs_a for item in run]
    n_total = 2 * 60
    assert 0.5 * n_total < len(flat) < 0.9 * n_total  # ~30 % missed
    assert any(cat not in ("chair", "table") for cat, _ in flat)  # some confused
    assert len({conf for _, conf in flat}) > 10 and all(0.05 <= conf <= 1.0 for _, conf in flat)


def test_extreme_noise_settings():
    none = GroundTruthPerception(TABLE, PerceptionConfig(miss_rate=1.0))
    assert none.detect(_obs()) == []
    confused = GroundTruthPerception(TABLE, PerceptionConfig(confusion_rate=1.0, vocabulary=VOCAB))
    truth = {400: "chair", 1000: "table"}
    names = set()
    for step in range(30):
        dets = confused.detect(_obs(step))
        assert all(d.category != truth[int(d.mask.sum())] for d in dets)
        names |= {d.category for d in dets}
    assert names <= set(VOCAB) - {"wall"}  # the vocabulary, less the structure categories
    assert names & {"sofa", "toilet"}  # categories this scene's table does not hold are among them


def test_confusion_needs_the_benchmark_vocabulary_not_the_scene_table():
    with pytest.raises(ValueError, match="vocabulary"):
        GroundTruthPerception(TABLE, PerceptionConfig(confusion_rate=0.2))
    p = build_perception(PerceptionConfig(confusion_rate=0.2), sensor_categories=TABLE, vocabulary=["sofa", "bed"])
    assert p.vocabulary == ["bed", "sofa"] and p.categories[1] == "chair"  # two channels, kept apart
    with pytest.raises(ValueError, match="empty"):
        build_perception(PerceptionConfig(), TABLE, vocabulary=[])


def test_bad_input_and_settings():
    p = GroundTruthPerception(TABLE, PerceptionConfig())
    obs = _obs()
    obs.semantic = None
    with pytest.raises(ValueError, match="semantic"):
        p.detect(obs)
    obs = _obs()
    obs.semantic = obs.semantic.astype(np.float32)
    with pytest.raises(TypeError, match="integer"):
        p.detect(obs)
    with pytest.raises(ValueError, match="miss_rate"):
        GroundTruthPerception(TABLE, PerceptionConfig(miss_rate=1.5))
    with pytest.raises(ValueError, match="table"):
        build_perception(PerceptionConfig(), None)


def test_registry(monkeypatch):
    assert {"gt", "yolo-world-sam"} <= set(available_backends())
    with pytest.raises(ValueError, match="unknown perception backend"):
        build_perception(PerceptionConfig(backend="nope"), TABLE)

    class Fixed:
        def __init__(self, config, categories):
            self.categories = categories

        def detect(self, observation):
            return []

    import metanav.perception as registry

    monkeypatch.setattr(registry, "_BACKENDS", dict(registry._BACKENDS))
    register_backend("fixed-test", Fixed)
    p = build_perception(PerceptionConfig(backend="fixed-test"), TABLE)
    assert isinstance(p, Perception) and p.categories is TABLE


def test_yolo_backend_is_resolved_lazily_and_names_the_missing_file(tmp_path):
    """The registry finds BENCH's YOLO-World+SAM backend by name (both spellings) and the backend's
    own check says which weight file is missing — nothing is downloaded, no model is loaded."""
    missing = tmp_path / "yolov8x-worldv2.pt"
    for name in ("yolo-world-sam", "yolo-world+sam"):
        cfg = PerceptionConfig(backend=name, yolo_world_weights=str(missing), sam_weights=str(tmp_path / "sam_l.pt"))
        with pytest.raises((FileNotFoundError, ValueError), match="yolo_world_weights|ultralytics"):
            build_perception(cfg, TABLE)
