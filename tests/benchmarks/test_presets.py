"""Real-stack presets: they load, and they keep the paper's setting of presets/paper.yaml."""

from __future__ import annotations

import pytest

from metanav.config import load_config

PAPER_KEYS = [
    ("sensor", "width"), ("sensor", "height"), ("sensor", "hfov_deg"), ("sensor", "height_m"),
    ("sensor", "tilt_deg"), ("sensor", "max_step_m"), ("agent", "max_steps"), ("planner", "replan_interval"),
    ("reflection", "buffer_size"), ("reasoning", "image_size"),
]


@pytest.mark.parametrize("preset", ["paper-gpt4o", "paper-vllm"])
def test_real_stack_presets_keep_the_paper_setting(preset: str) -> None:
    paper = load_config("paper")
    cfg = load_config(preset)
    for section, key in PAPER_KEYS:
        assert getattr(getattr(cfg, section), key) == getattr(getattr(paper, section), key), (section, key)
    assert (cfg.sensor.width, cfg.sensor.hfov_deg, cfg.planner.replan_interval, cfg.reflection.buffer_size) == (
        1280, 120.0, 3, 5)
    assert cfg.reasoning.backend == "openai" and cfg.perception.backend == "yolo-world-sam"
    assert cfg.perception.yolo_world_weights and cfg.perception.sam_weights
    assert len(cfg.perception.vocabulary) == len(set(cfg.perception.vocabulary)) > 50


def test_gpt4o_and_vllm_endpoints() -> None:
    gpt = load_config("paper-gpt4o")
    assert gpt.reasoning.model == "gpt-4o" and gpt.reasoning.base_url == ""  # OpenAI API or $OPENAI_BASE_URL
    vllm = load_config("paper-vllm", overrides=["reasoning.model=my-model"])
    assert vllm.reasoning.base_url.startswith("http://localhost:8000") and vllm.reasoning.model == "my-model"
    real = load_config("paper-gpt4o", overrides=["eval.data=/data/goat/val_unseen", "habitat.scenes_dir=/data/hm3d"])
    assert real.habitat.scenes_dir == "/data/hm3d" and real.eval.env == "auto"
