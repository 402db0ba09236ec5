"""Names that say what a number is — redundancy of successes, the offline scorer's
latency, gt perception's known limit — demo's run page, and "1 episode" on sensitivity plots."""

from __future__ import annotations

import evalfakes as F

from metanav.cli import main
from metanav.commands.demo import _print_result
from metanav.config import load_config
from metanav.evaluation.run.harness import run_evaluation
from metanav.evaluation.scoring.paired import load_records
from metanav.evaluation.scoring.report import render_report
from metanav.viz.plots import sensitivity_title

FLAGS = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20",
         "reasoning.backend=offline"]


def test_names_say_what_the_numbers_are(capsys, tmp_path):
    eps = F.make_goat_episodes(2)
    cfg = load_config("fast", "metanav", [*FLAGS, "eval.episodes=2"])
    good = run_evaluation(cfg, tmp_path / "good", episodes=eps, factory=F.FakeFactory())
    run_evaluation(cfg, tmp_path / "bad", episodes=eps, factory=F.FakeFactory(give_up_after=2))
    assert main(["compare", str(tmp_path / "good"), str(tmp_path / "bad")]) == 0
    out = capsys.readouterr().out
    assert "| redundancy (successes) |" in out and "| redundancy |" not in out
    report = (tmp_path / "good" / "report.md").read_text()
    assert "offline MiniLM scorer" in report and "VLM inference" not in report
    records = load_records(tmp_path / "good")
    records[0].failures.append("step 0: perception could not read the goal image (gt perception needs "
                               "Observation.semantic (the semantic sensor's instance ids)): scoring without it")
    text = render_report({**good, "failures": 1}, records=records)
    assert "recorded failures: 1" not in text and "1 the known limit of gt perception" in text
    _print_result(good, [r for r in records if r.episode_index == 0], tmp_path / "demo", [])
    assert f"run page: {tmp_path / 'demo' / 'run' / 'report.html'}" in capsys.readouterr().out
    assert sensitivity_title("replan_interval", [{"episodes": 1}]) == "sensitivity to replan_interval (1 episode each)"
