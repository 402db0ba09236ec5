"""Ablation / sweep plumbing: every configuration on the same episodes, one folder each, a combined
table and the sensitivity plot; bad parameters fail before anything runs."""

from __future__ import annotations

import evalfakes as F
import pytest

from metanav.config import ConfigError, load_config
from metanav.evaluation.run.experiments import parse_values, run_many, sweep_key, write_combined
from metanav.viz.plots import plot_sensitivity


def test_sweep_keys_and_values():
    assert sweep_key("replan_interval") == "planner.replan_interval"
    assert sweep_key("buffer_size") == "reflection.buffer_size"
    assert sweep_key("planner.sigma_m") == "planner.sigma_m"
    with pytest.raises(ConfigError, match="unknown sweep parameter"):
        sweep_key("sigma_m")
    assert parse_values("1, 2,3") == ["1", "2", "3"]
    with pytest.raises(ConfigError):
        parse_values(" , ")
    with pytest.raises(ConfigError, match="repeats"):
        parse_values("1,1")


def test_run_many_shares_episodes_and_writes_combined_report(tmp_path, monkeypatch):
    from metanav.evaluation.run import harness  # run_many loads the episodes through the harness's preflight

    monkeypatch.setattr(harness, "load_episodes", lambda config: F.make_goat_episodes(3))
    flags = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=50"]
    items = [(f"replan_interval={v}", load_config("fast", "metanav", [*flags, f"planner.replan_interval={v}"]),
              tmp_path / f"replan_interval={v}") for v in (1, 3)]
    summaries = run_many(items, factory=F.FakeFactory())
    assert [s["agent"] for s in summaries] == ["replan_interval=1", "replan_interval=3"]
    assert all(s["episodes"] == 3 for s in summaries)
    table = write_combined(tmp_path, "Sensitivity", list(zip(["1", "3"], summaries)), "replan_interval")
    assert table.count("\n") == 3 and "| 1 |" in table
    assert (tmp_path / "report.md").is_file() and (tmp_path / "sr_spl_by_configuration.png").is_file()
    assert plot_sensitivity("replan_interval", [1, 3], summaries, tmp_path / "s.png").is_file()
    # a folder holding another config is refused before any configuration runs
    bad = [(items[0][0], items[1][1], items[0][2])]
    with pytest.raises(ConfigError, match="different config"):
        run_many(bad, factory=F.FakeFactory())
