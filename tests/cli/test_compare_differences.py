"""Compare names the settings its runs differ in, takes a folder as --reference,
and pairs runs of different episode counts on the episodes they share."""

from __future__ import annotations

import json

import evalfakes as F
from cli_runner import run_cli as _run

from metanav.config import load_config
from metanav.evaluation.run.harness import run_evaluation

FLAGS = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20"]


def _two_runs(tmp_path):
    """run1: 1 episode, planner.alpha=1.0; run2: 2 episodes, planner.alpha=0.5 (same agent name)."""
    eps = F.make_goat_episodes(2)
    for name, n, alpha in (("run1", 1, 1.0), ("run2", 2, 0.5)):
        cfg = load_config("fast", "metanav", [*FLAGS, f"eval.episodes={n}", f"planner.alpha={alpha}"])
        run_evaluation(cfg, tmp_path / name, episodes=eps[:n], factory=F.FakeFactory())
    return str(tmp_path / "run1"), str(tmp_path / "run2")


def test_compare_names_differing_settings_and_pairs_shared_episodes(capsys, tmp_path):
    run1, run2 = _two_runs(tmp_path)
    rc, out, err = _run(capsys, "compare", run1, run2, "--reference", run2)
    assert rc == 0, err
    assert "| metanav (planner.alpha=0.5) |" in out and "| metanav (planner.alpha=1.0) |" in out
    assert "`planner.alpha`" in out and "metanav (run1)" not in out
    assert "Paired on 1 shared episode; left out: 1 episode of metanav (planner.alpha=0.5)" in out
    rc, out, err = _run(capsys, "compare", run1, run2, "--json", "--reference", "metanav (planner.alpha=0.5)")
    assert rc == 0, err
    result = json.loads(out)
    assert result["reference"] == "metanav (planner.alpha=0.5)"
    assert result["differing_settings"]["planner.alpha"] == {"metanav (planner.alpha=1.0)": 1.0,
                                                             "metanav (planner.alpha=0.5)": 0.5}
    assert result["pairing"] == {"shared_episodes": 1, "left_out": {"metanav (planner.alpha=1.0)": 0,
                                                                    "metanav (planner.alpha=0.5)": 1}}
    assert result["paired"]["episodes"] == 1


def test_compare_reference_names_no_run_in_one_line(capsys, tmp_path):
    run1, run2 = _two_runs(tmp_path)
    rc, _, err = _run(capsys, "compare", run1, run2, "--reference", str(tmp_path / "run3"), "--out", str(tmp_path / "cmp"))
    assert rc == 2 and "--reference" in err and "run folder" in err and "row label" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "cmp").exists()
