"""End to end on the real stack: the embedded environment with the offline MetaNav agent (short
episodes: a few steps per subtask) through ``metanav demo`` (GOAT chaining, pictures) and
``metanav eval`` (EQA judging)."""

from __future__ import annotations

import json

import numpy as np
from PIL import Image

from metanav.cli import main

REQUIRED = ("benchmark", "agent", "episodes", "subtasks", "success_rate", "spl", "per_goal_type", "llm_match",
            "llm_spl", "calls_per_episode", "latency_ms", "wandering", "repaired_answers", "fallback_answers")


def test_demo_goat_episode_embedded_metanav(tmp_path, capsys):
    out = tmp_path / "demo"
    rc = main(["demo", "--out", str(out), "--subtasks", "2", "agent.max_steps=3"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "SR " in text and "SPL " in text and "report:" in text
    listed = [line.strip() for line in text.splitlines() if line.strip().endswith((".png", ".gif"))]
    assert any(p.endswith("_map.png") for p in listed) and any(p.endswith(".gif") for p in listed)
    assert any("/scene/" in p for p in listed)  # SIM's scene pictures are kept
    for p in listed:
        img = np.asarray(Image.open(p).convert("RGB"), dtype=np.float64)
        assert img.std() > 10, f"{p} looks blank"

    run = out / "run"
    summary = json.loads((run / "summary.json").read_text())
    for key in REQUIRED:
        assert key in summary, key
    assert summary["benchmark"] == "goat" and summary["episodes"] == 1 and summary["subtasks"] == 2
    assert 0.0 <= summary["success_rate"] <= 1.0 and 0.0 <= summary["spl"] <= 1.0
    for key in ("projection", "fusion", "scoring", "vlm", "reflection"):
        assert key in summary["latency_ms"]
    assert summary["latency_ms"]["projection"] > 0 and summary["latency_ms"]["fusion"] > 0
    assert summary["calls_per_episode"]["total"] > 0
    recs = [json.loads(line) for line in (run / "episodes.jsonl").read_text().splitlines()]
    assert [r["subtask_index"] for r in recs] == [0, 1]
    assert recs[1]["trajectory"][0] == recs[0]["trajectory"][-1]  # GOAT subtasks chain
    for r in recs:
        assert r["shortest_path_m"] > 0 and 1 <= len(r["trajectory"]) <= 4
        assert r["path_length_m"] <= 3 * 1.0 + 1e-6  # ≤ 1 m per step
    assert "## Headline" in (run / "report.md").read_text()


def test_eval_eqa_embedded_is_judged(tmp_path, capsys):
    out = tmp_path / "eqa"
    rc = main(["eval", "--benchmark", "eqa", "--episodes", "1", "--out", str(out), "--no-progress",
               "eval.pictures=0", "eval.videos=0", "agent.max_steps=2"])
    assert rc == 0 and "LLM-Match" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    (rec,) = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert rec["goal_type"] == "question" and rec["reference_answer"]
    assert rec["judge_mark"] in (1.0, 2.0, 3.0, 4.0, 5.0)
    assert rec["llm_match"] == 100.0 * (rec["judge_mark"] - 1) / 4
    assert summary["llm_match"] == rec["llm_match"]
    assert summary["llm_spl"] is not None and 0.0 <= summary["llm_spl"] <= 100.0
