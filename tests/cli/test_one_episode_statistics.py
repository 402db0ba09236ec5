"""A number from one episode is printed without an interval, a Δ from one paired
episode gets no shown / not-shown verdict, and the ≥ 2-episode rule is printed where users read."""

from __future__ import annotations

import json

import evalfakes as F
from cli_runner import run_cli as _run

from metanav.config import load_config
from metanav.evaluation.run.harness import run_evaluation

FLAGS = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20",
         "eval.episodes=1"]


def test_one_episode_prints_no_interval_and_no_verdict(capsys, tmp_path):
    eps = F.make_goat_episodes(1)
    for name, alpha in (("a", 1.0), ("b", 0.5)):
        cfg = load_config("fast", "metanav", [*FLAGS, f"planner.alpha={alpha}"])
        run_evaluation(cfg, tmp_path / name, episodes=eps, factory=F.FakeFactory(give_up_after=2 if name == "b" else None))
    report = (tmp_path / "a" / "report.md").read_text()
    assert "| SR (%) | 100.0 (1 episode: no CI) |" in report
    assert "[100.0, 100.0]" not in report and "need at least 2 episodes" in report
    rc, out, err = _run(capsys, "compare", str(tmp_path / "a"), str(tmp_path / "b"))
    assert rc == 0, err
    assert "(1 episode: no CI)" in out and "[100.0, 100.0]" not in out and "**shown**" not in out.split("|---")[-1]
    assert "need at least 2 episodes" in out
    rc, out, _ = _run(capsys, "compare", str(tmp_path / "a"), str(tmp_path / "b"), "--json")
    paired = json.loads(out)["paired"]
    assert paired["success_rate"]["shown"] is None and paired["spl"]["shown"] is None
