"""Metric functions against hand-computed episodes (DESIGN §3): SR, SPL with a detour and a failure,
GOAT chaining, LLM-Match / LLM-SPL, the wandering diagnostic and episode-level bootstrap CIs."""

from __future__ import annotations

import math

import evalfakes as F
import numpy as np
import pytest

from metanav.config import load_config
from metanav.evaluation.run.runner import run_episode
from metanav.evaluation.scoring import metrics
from metanav.evaluation.scoring.summary import summarize


@pytest.fixture(scope="module")
def config():
    return load_config("fast", "metanav", ["eval.bootstrap_samples=200"])


def test_path_length_and_spl_by_hand():
    assert metrics.path_length([[0, 0, 0], [3, 0, 0], [3, 0, 4]]) == pytest.approx(7.0)
    assert metrics.path_length([[1, 0, 1]]) == 0.0
    # detour: shortest 5 m, walked 7 m -> 5/7; a failure scores 0 whatever the path
    assert metrics.spl(True, 5.0, 7.0) == pytest.approx(5 / 7)
    assert metrics.spl(False, 5.0, 5.0) == 0.0
    # walking less than the geodesic (start already inside the success radius) caps at 1
    assert metrics.spl(True, 0.8, 0.0) == 1.0
    assert metrics.spl(True, 0.0, 0.0) == 1.0
    with pytest.raises(ValueError, match="travelled"):
        metrics.spl(True, 1.0, -1.0)


def test_success_radius_is_strict_and_configurable():
    assert metrics.is_success(0.99, 1.0)
    assert not metrics.is_success(1.0, 1.0)
    assert not metrics.is_success(0.3, 0.25)
    assert not metrics.is_success(math.inf, 1.0)
    with pytest.raises(ValueError):
        metrics.is_success(math.nan, 1.0)


def test_goat_chained_episode_with_detour(config):
    # start (1,1); goal 1 at (4,5): d0 = 5. Detour via (1,5): 4 m + 3 m = 7 m -> SPL 5/7.
    # subtask 2 starts where subtask 1 ended, (4,5); goal (4,9): d0 = 4; via (1,5): 3 m + 5 m -> SPL 4/8.
    episode = F.goat_episode(0, [(4.0, 5.0), (4.0, 9.0)])
    recs = run_episode(F.FakeEnv(), F.StandInAgent(detour=(1.0, 5.0)), episode, config)
    a, b = recs
    assert (a.success, b.success) == (True, True)
    assert a.shortest_path_m == pytest.approx(5.0) and a.path_length_m == pytest.approx(7.0)
    assert a.spl == pytest.approx(5 / 7)
    assert b.trajectory[0] == pytest.approx([4.0, 0.0, 5.0])
    assert b.shortest_path_m == pytest.approx(4.0) and b.path_length_m == pytest.approx(8.0)
    assert b.spl == pytest.approx(0.5)
    assert a.path_redundancy == pytest.approx(7 / 5)
    assert a.steps == 7 and a.stopped


def test_failure_and_step_budget(config):
    episode = F.goat_episode(0, [(1.0, 9.0)])
    (rec,) = run_episode(F.FakeEnv(), F.StandInAgent(give_up_after=2), episode, config)
    assert rec.success is False and rec.spl == 0.0
    assert rec.path_length_m == pytest.approx(2.0) and rec.distance_to_goal_m == pytest.approx(6.0)
    short = load_config("fast", "metanav", ["agent.max_steps=3"])
    (rec,) = run_episode(F.FakeEnv(), F.StandInAgent(), episode, short)
    assert rec.steps == 3 and not rec.stopped and rec.success is False


def test_llm_match_and_llm_spl_by_hand():
    assert [metrics.llm_match_score(s) for s in (1, 2, 3, 4, 5)] == [0.0, 25.0, 50.0, 75.0, 100.0]
    assert metrics.llm_match_score(None) == 0.0  # missing answer -> mark 1
    assert metrics.llm_match_score(9) == 100.0 and metrics.llm_match_score(0) == 0.0
    assert metrics.llm_spl(100.0, 10.0, 20.0) == pytest.approx(50.0)
    assert metrics.llm_spl(75.0, 10.0, 5.0) == pytest.approx(75.0)
    assert metrics.llm_spl(75.0, None, 5.0) is None


def test_eqa_episode_is_judged(config):
    # start (1,1) -> (1,5): p = 4 m; reference path 2 m; right answer -> mark 5 -> 100 · 2/4 = 50
    from metanav.evaluation.run.harness import backend_judge

    judge = backend_judge(F.FakeBackend())
    ep = F.eqa_episode(0, (1.0, 5.0), answer="Blue", reference_path=2.0)
    (rec,) = run_episode(F.FakeEnv(), F.StandInAgent(answer="blue"), ep, config, judge=judge)
    assert rec.answer == "blue" and rec.judge_mark == 5.0
    assert rec.llm_match == 100.0 and rec.llm_spl == pytest.approx(50.0)
    assert rec.calls["judge"] == 1
    ep = F.eqa_episode(1, (1.0, 5.0), answer="red", reference_path=None)
    (rec,) = run_episode(F.FakeEnv(), F.StandInAgent(answer="blue"), ep, config, judge=judge)
    assert rec.llm_match == 0.0 and rec.llm_spl is None


def test_wandering_diagnostic_by_hand():
    line = [[x, 0, 0] for x in range(6)]
    assert metrics.revisit_rate(line) == 0.0 and metrics.oscillation_count(line) == 0
    back_and_forth = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 0, 0], [0, 0, 0]]
    # t=3 (x=1): only x=0 is >= 3 steps back -> no; t=4 (x=0): x=0 is -> revisit. 1 of 4 steps.
    assert metrics.revisit_rate(back_and_forth, radius_m=0.5, min_gap=3) == pytest.approx(0.25)
    assert metrics.oscillation_count(back_and_forth) == 1
    assert metrics.oscillation_count([[0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0]]) == 2
    assert metrics.path_redundancy(7.0, 5.0) == pytest.approx(1.4)
    assert metrics.path_redundancy(1.0, 0.0) is None and metrics.path_redundancy(1.0, math.inf) is None


def test_bootstrap_resamples_episodes():
    # subtask-weighted mean: 3 successes of 4 subtasks
    mean, low, high = metrics.bootstrap_ci([[1, 1, 1], [0]], samples=500, seed=1)
    assert mean == pytest.approx(0.75) and 0.0 <= low <= mean <= high <= 1.0
    assert metrics.bootstrap_ci([[0.5, 0.5]], samples=100) == (0.5, 0.5, 0.5)
    assert metrics.bootstrap_ci([[1], [1], [1]])[1:] == (1.0, 1.0)
    assert all(math.isnan(v) for v in metrics.bootstrap_ci([]))
    rng = np.random.default_rng(0)
    groups = [[float(v)] for v in rng.random(200) < 0.6]
    mean, low, high = metrics.bootstrap_ci(groups, samples=1000, seed=0)
    assert low < mean < high and 0.05 < high - low < 0.2  # ~±7 points for n=200, p=0.6
    with pytest.raises(ValueError):
        metrics.bootstrap_ci(groups, level=1.5)


def test_summary_per_goal_type_and_keys(config):
    episodes = [F.goat_episode(0, [(4.0, 5.0), (4.0, 9.0)]), F.goat_episode(1, [(9.0, 9.0), (1.0, 9.0)])]
    recs = run_episode(F.FakeEnv(), F.StandInAgent(), episodes[0], config, episode_index=0)
    recs += run_episode(F.FakeEnv(), F.StandInAgent(give_up_after=3), episodes[1], config, episode_index=1)
    s = summarize(recs, config, "stand-in")
    assert s["episodes"] == 2 and s["subtasks"] == 4
    assert s["success_rate"] == pytest.approx(0.5)
    assert s["per_goal_type"]["object"]["success_rate"] == pytest.approx(0.5)
    assert s["per_goal_type"]["description"]["success_rate"] == pytest.approx(0.5)
    assert s["spl"] == pytest.approx(0.5)  # straight paths: SPL 1 for each success
    for key in ("projection", "fusion", "scoring", "vlm", "reflection"):
        assert s["latency_ms"][key] is not None
    assert s["headline"]["success_rate"]["episodes"] == 2 and s["headline"]["success_rate"]["n"] == 4
    assert set(s["calls_per_episode"]) >= {"navigation", "reflection", "summary", "total"}
    assert s["repaired_answers"] == 4


def test_both_protocols_from_one_trajectory():
    """paper: < 1 m at the end, stopped or not; official: < 0.25 m and only an explicit STOP (GOAT)."""
    cfg = load_config("fast", "metanav", ["agent.max_steps=3"])
    # 3 m straight ahead: the 3-step budget ends on the goal before the agent could STOP
    (rec,) = run_episode(F.FakeEnv(), F.StandInAgent(), F.goat_episode(0, [(1.0, 4.0)]), cfg)
    assert not rec.stopped and rec.distance_to_goal_m == pytest.approx(0.0)
    assert rec.protocols == {"paper": {"success": True, "spl": 1.0}, "official": {"success": False, "spl": 0.0}}
    # stopping 0.5 m short: inside the paper's 1 m, outside the official 0.25 m
    cfg = load_config("fast", "metanav", [])
    (rec,) = run_episode(F.FakeEnv(), F.StandInAgent(give_up_after=3), F.goat_episode(0, [(1.0, 4.5)]), cfg)
    assert rec.stopped and rec.distance_to_goal_m == pytest.approx(0.5)
    assert rec.protocols["paper"]["success"] and not rec.protocols["official"]["success"]
    # the run's protocol decides the headline fields; the other is still recorded
    official = load_config("fast", "metanav", ["eval.protocol=official"])
    (rec,) = run_episode(F.FakeEnv(), F.StandInAgent(give_up_after=3), F.goat_episode(0, [(1.0, 4.5)]), official)
    assert rec.success is False and rec.protocols["paper"]["success"] is True
    # a stop on the goal succeeds under both, with the same SPL
    (rec,) = run_episode(F.FakeEnv(), F.StandInAgent(), F.goat_episode(0, [(1.0, 4.0)]), official)
    assert rec.stopped and rec.protocols["official"] == rec.protocols["paper"] == {"success": True, "spl": 1.0}


def test_protocol_budgets_and_choices():
    from metanav.evaluation.scoring.protocols import protocol_for, scored_protocols

    assert protocol_for("official", "ovon").max_steps == 500 and protocol_for("official", "goat").max_steps is None
    assert protocol_for("paper", "goat", radius_override_m=0.5).success_radius_m == 0.5
    goat = load_config("fast", "metanav", [])
    assert [p.name for p in scored_protocols(goat)] == ["paper", "official"]  # same budget: both
    ovon = load_config("fast", "metanav", ["eval.benchmark=ovon"])
    assert [p.name for p in scored_protocols(ovon)] == ["paper"]  # 50 vs 500 steps: only its own
    with pytest.raises(ValueError, match="paper, official"):
        protocol_for("3d-mem", "goat")


def test_seed_split():
    from metanav.evaluation.scoring.seeds import REPORT_SEEDS, refuse_tuning_on_report_seeds, split_of

    assert split_of(load_config("fast", "metanav", ["eval.seed=1000"])) == "development"
    report = load_config("fast", "metanav", [f"eval.seed={REPORT_SEEDS.start}"])
    assert split_of(report) == "report"
    assert split_of(load_config("fast", "metanav", [f"eval.seed={REPORT_SEEDS.stop}"])) == "development"
    assert split_of(load_config("fast", "metanav", ["eval.data=/some/files"])) == "external"
    with pytest.raises(ValueError, match="report seed"):
        refuse_tuning_on_report_seeds(report, "sweep")
