"""End to end on the real stack: ``metanav eval`` with the embedded environment and the offline
MetaNav agent (short episodes: a few steps per subtask), GOAT chaining and EQA judging included."""

from __future__ import annotations

import json

import numpy as np
from PIL import Image

from metanav.cli import main
from metanav.config import load_config
from metanav.evaluation.harness import run_evaluation

REQUIRED = ("benchmark", "agent", "episodes", "subtasks", "success_rate", "spl", "per_goal_type", "llm_match",
            "llm_spl", "calls_per_episode", "latency_ms", "wandering", "repaired_answers", "fallback_answers")


def test_eval_goat_embedded_metanav(tmp_path, capsys):
    out = tmp_path / "goat"
    rc = main(["eval", "--benchmark", "goat", "--episodes", "1", "--out", str(out), "--no-progress",
               "agent.max_steps=3", "sim.goat_min_subtasks=2", "sim.goat_max_subtasks=2"])
    assert rc == 0
    assert "| metanav |" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    for key in REQUIRED:
        assert key in summary, key
    assert summary["episodes"] == 1 and summary["subtasks"] == 2
    assert 0.0 <= summary["success_rate"] <= 1.0 and 0.0 <= summary["spl"] <= 1.0
    for key in ("projection", "fusion", "scoring", "vlm", "reflection"):
        assert key in summary["latency_ms"]
    assert summary["latency_ms"]["projection"] > 0 and summary["latency_ms"]["fusion"] > 0
    assert summary["calls_per_episode"]["total"] > 0
    recs = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert [r["subtask_index"] for r in recs] == [0, 1]
    assert recs[1]["trajectory"][0] == recs[0]["trajectory"][-1]  # GOAT subtasks chain
    for r in recs:
        assert r["shortest_path_m"] > 0 and 1 <= len(r["trajectory"]) <= 4
        assert r["path_length_m"] <= 3 * 1.0 + 1e-6  # ≤ 1 m per step
    pics = sorted((out / "pictures").iterdir())
    assert any(p.name.endswith("_map.png") for p in pics) and any(p.suffix == ".gif" for p in pics)
    for p in pics:
        img = np.asarray(Image.open(p).convert("RGB"), dtype=np.float64)
        assert img.std() > 10, f"{p.name} looks blank"
    assert "## Headline" in (out / "report.md").read_text()


def test_eval_eqa_embedded_is_judged(tmp_path):
    cfg = load_config("fast", "metanav", ["eval.benchmark=eqa", "eval.episodes=1", "eval.progress=false",
                                          "eval.pictures=0", "eval.videos=0", "agent.max_steps=2"])
    summary = run_evaluation(cfg, tmp_path / "eqa")
    (rec,) = [json.loads(line) for line in (tmp_path / "eqa" / "episodes.jsonl").read_text().splitlines()]
    assert rec["goal_type"] == "question" and rec["reference_answer"]
    assert rec["judge_mark"] in (1.0, 2.0, 3.0, 4.0, 5.0)
    assert rec["llm_match"] == 100.0 * (rec["judge_mark"] - 1) / 4
    assert summary["llm_match"] == rec["llm_match"]
    assert summary["llm_spl"] is not None and 0.0 <= summary["llm_spl"] <= 100.0
