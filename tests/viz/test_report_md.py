"""report.md: the per-subtask table, EQA wording, singular counts and path redundancy split by outcome."""

from __future__ import annotations

import evalfakes as F

from metanav.config import load_config
from metanav.evaluation.run.harness import backend_judge
from metanav.evaluation.run.runner import run_episode
from metanav.evaluation.scoring.report import render_report, write_outputs
from metanav.evaluation.scoring.summary import summarize


def _config(*extra: str):
    return load_config("fast", "metanav", ["eval.plots=false", "eval.bootstrap_samples=50", *extra])


def test_goat_report_lists_every_subtask_and_splits_redundancy(tmp_path):
    config = _config()
    episode = F.goat_episode(0, [(4.0, 5.0), (8.0, 2.0)])
    records = run_episode(F.FakeEnv(), F.StandInAgent(give_up_after=3), episode, config)
    text = render_report(summarize(records, config, "metanav"), (), records)
    assert "1 episode, 2 subtasks" in text and "1 episodes" not in text
    assert "## Every subtask" in text and text.count("| 0 (") == 2  # one row per subtask
    assert "path redundancy, successful subtasks | path redundancy, failed subtasks" in text
    assert "not that it did better than optimal" in text


def test_eqa_report_speaks_of_questions(tmp_path):
    config = _config("eval.benchmark=eqa")
    episode = F.eqa_episode(0, (4.0, 4.0), "blue", 6.0)
    records = run_episode(F.FakeEnv(), F.StandInAgent(answer="red"), episode, config,
                          judge=backend_judge(F.FakeBackend()))
    out = tmp_path / "eqa"
    out.mkdir()
    write_outputs(out, config, records, "metanav")
    text = (out / "report.md").read_text()
    assert "1 question ·" in text and "## Every question" in text
    assert "| question | answer | reference answer | judge mark (1–5) |" in text
    assert "| red |" in text and "| blue |" in text  # the answer and the reference
    assert "path redundancy" not in text and "subtasks ended by the agent" not in text
