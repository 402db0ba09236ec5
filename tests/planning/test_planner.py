"""Frontier selection and commitment: scoring only at replan points, f* = argmax U, variants."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from metanav.planning.config import PlannerConfig
from metanav.planning.planner import FrontierPlanner
from metanav.types import FrontierRegion


def _frontier(fid: int, x: float, z: float) -> FrontierRegion:
    c = np.array([x, 0.0, z])
    return FrontierRegion(fid, c, c - 0.5, c + 0.5, 20, approach_point=c.copy())


class StraightLineMap:
    """A real distance map: Euclidean floor distance, with some points walled off (inf)."""

    def __init__(self, walled: Sequence[tuple[float, float]] = ()) -> None:
        self.walled = [np.array(w) for w in walled]

    def distances_from(self, start: np.ndarray, points: np.ndarray) -> np.ndarray:
        d = np.linalg.norm(points[:, [0, 2]] - start[[0, 2]], axis=1)
        for i, p in enumerate(points):
            if any(np.allclose(p[[0, 2]], w) for w in self.walled):
                d[i] = np.inf
        return d


class FixedScorer:
    """Scores given per frontier id; counts how often it is asked (the model-call count)."""

    def __init__(self, scores: dict[int, float]) -> None:
        self.scores = scores
        self.calls = 0
        self.asked: list[list[int]] = []

    def __call__(self, frontiers: Sequence[FrontierRegion]) -> tuple[dict[int, float], str]:
        self.calls += 1
        self.asked.append([f.region_id for f in frontiers])
        return {f.region_id: self.scores.get(f.region_id, 0.5) for f in frontiers}, "fixed"


NO_VISITS = (np.zeros((0, 3)), np.zeros(0, dtype=int))


def _run(planner: FrontierPlanner, frontiers: list[FrontierRegion], steps: int, pos=(0.0, 0.0, 0.0)):
    out = []
    for t in range(steps):
        out.append(planner.step(t, np.array(pos), frontiers, StraightLineMap(), *NO_VISITS))
    return out


@pytest.mark.parametrize("n_replan,expected_calls", [(1, 9), (2, 5), (3, 3), (5, 2)])
def test_scoring_only_every_n_replan_steps(n_replan: int, expected_calls: int) -> None:
    scorer = FixedScorer({1: 0.9, 2: 0.1})
    planner = FrontierPlanner(PlannerConfig(replan_interval=n_replan), scorer)
    frontiers = [_frontier(1, 8.0, 0.0), _frontier(2, -8.0, 0.0)]
    decisions = _run(planner, frontiers, 9)
    assert scorer.calls == expected_calls  # ceil(9 / N_replan)
    assert all(d is not None and d.frontier_id == 1 for d in decisions)
    assert sum(d.step == t for t, d in enumerate(decisions)) == expected_calls


def test_utility_choice_by_hand() -> None:
    # s_sem: f1 0.9 at 10 m, f2 0.7 at 2 m; c_geo: f1 1, f2 0; U1 = 0.9 − 0.3 = 0.6, U2 = 0.7
    scorer = FixedScorer({1: 0.9, 2: 0.7})
    frontiers = [_frontier(1, 10.0, 0.0), _frontier(2, 2.0, 0.0)]
    d = FrontierPlanner(PlannerConfig(), scorer).step(0, np.zeros(3), frontiers, StraightLineMap(), *NO_VISITS)
    assert d is not None and d.frontier_id == 2
    assert d.terms[1]["U"] == pytest.approx(0.6) and d.terms[2]["U"] == pytest.approx(0.7)
    g = FrontierPlanner(PlannerConfig(selection="greedy"), scorer).step(
        0, np.zeros(3), frontiers, StraightLineMap(), *NO_VISITS
    )
    assert g is not None and g.frontier_id == 1  # greedy ignores distance


def test_episodic_penalty_steers_away_from_footprints() -> None:
    scorer = FixedScorer({1: 0.8, 2: 0.6})
    frontiers = [_frontier(1, 1.0, 0.0), _frontier(2, -1.0, 0.0)]
    visited = np.array([[1.0, 0.0, 0.0], [1.2, 0.0, 0.0], [0.8, 0.0, 0.1]])
    steps = np.array([3, 4, 5])
    d = FrontierPlanner(PlannerConfig(), scorer).step(6, np.zeros(3), frontiers, StraightLineMap(), visited, steps)
    assert d is not None and d.frontier_id == 2
    assert d.terms[1]["p_ep"] > 2.0 and d.terms[2]["p_ep"] < 0.5  # 2 m away: e^{-2} per visit


def test_replans_when_waypoint_reached_or_frontier_gone() -> None:
    scorer = FixedScorer({1: 0.9, 2: 0.5, 3: 0.4})
    planner = FrontierPlanner(PlannerConfig(replan_interval=10, reach_radius_m=0.5), scorer)
    fs = [_frontier(1, 3.0, 0.0), _frontier(2, -3.0, 0.0), _frontier(3, 0.0, 5.0)]
    m = StraightLineMap()
    assert planner.step(0, np.zeros(3), fs, m, *NO_VISITS).frontier_id == 1
    assert planner.step(1, np.array([1.0, 0, 0]), fs, m, *NO_VISITS).step == 0  # still committed
    reached = planner.step(2, np.array([2.8, 0, 0]), fs, m, *NO_VISITS)
    assert scorer.calls == 2 and "reached" in reached.reason
    gone = planner.step(3, np.array([2.8, 0, 0]), [fs[1], fs[2]], m, *NO_VISITS)
    assert scorer.calls == 3 and gone.frontier_id in (2, 3) and "gone" in gone.reason


def test_unreachable_frontiers_are_skipped_and_rechosen_without_a_new_call() -> None:
    scorer = FixedScorer({1: 0.95, 2: 0.6, 3: 0.5})
    planner = FrontierPlanner(PlannerConfig(), scorer)
    fs = [_frontier(1, 2.0, 0.0), _frontier(2, -2.0, 0.0), _frontier(3, 0.0, 2.0)]
    walled = StraightLineMap(walled=[(2.0, 0.0)])  # frontier 1 is behind a wall: no path
    d = planner.step(0, np.zeros(3), fs, walled, *NO_VISITS)
    assert d.frontier_id == 2 and 1 not in d.terms
    planner.mark_unreachable(2, 0)  # e.g. the path planner failed for it after all
    again = planner.step(0, np.zeros(3), fs, walled, *NO_VISITS)
    assert again.frontier_id == 3 and scorer.calls == 1 and not again.scored
    # all unreachable -> None (the agent then explores without frontiers)
    planner.mark_unreachable(3, 0)
    assert planner.step(1, np.zeros(3), fs, walled, *NO_VISITS) is None


def test_unreachable_mark_expires() -> None:
    planner = FrontierPlanner(PlannerConfig(selection="nearest", unreachable_ttl_steps=3), None)
    fs = [_frontier(1, 1.0, 0.0), _frontier(2, 5.0, 0.0)]
    planner.mark_unreachable(1, 0)
    assert planner.step(1, np.zeros(3), fs, StraightLineMap(), *NO_VISITS).frontier_id == 2
    planner.force_replan("test")
    assert planner.step(3, np.zeros(3), fs, StraightLineMap(), *NO_VISITS).frontier_id == 1


def test_nearest_and_random_make_no_scoring_call() -> None:
    fs = [_frontier(i, float(i), 0.0) for i in range(1, 6)]
    near = FrontierPlanner(PlannerConfig(selection="nearest"), None)
    assert near.step(0, np.zeros(3), fs, StraightLineMap(), *NO_VISITS).frontier_id == 1
    picks = []
    for _ in range(2):
        rnd = FrontierPlanner(PlannerConfig(selection="random", replan_interval=1), None, seed=7)
        picks.append([d.frontier_id for d in _run(rnd, fs, 12)])
    assert picks[0] == picks[1] and len(set(picks[0])) > 1  # seeded, and actually random


def test_flip_flops_count_a_b_a() -> None:
    planner = FrontierPlanner(PlannerConfig(selection="nearest"), None)
    planner.history = [1, 2, 1, 2, 3, 3]
    assert planner.flip_flops() == 2


def test_bad_config_is_rejected() -> None:
    with pytest.raises(ValueError, match="selection"):
        FrontierPlanner(PlannerConfig(selection="best"), None)
    with pytest.raises(ValueError, match="replan_interval"):
        FrontierPlanner(PlannerConfig(replan_interval=0), None)
    with pytest.raises(ValueError, match="scoring function"):
        FrontierPlanner(PlannerConfig(selection="utility"), None)


def test_a_vanished_frontier_is_followed_when_it_moved() -> None:
    scorer = FixedScorer({1: 0.9, 2: 0.2, 5: 0.9})
    planner = FrontierPlanner(PlannerConfig(replan_interval=3, follow_radius_m=2.0), scorer)
    m = StraightLineMap()
    planner.step(0, np.zeros(3), [_frontier(1, 5.0, 0.0), _frontier(2, -5.0, 0.0)], m, *NO_VISITS)
    # the map re-segmented frontier 1 as the agent walked: id 5, 1.2 m further on
    d = planner.step(1, np.array([1.0, 0, 0]), [_frontier(5, 6.2, 0.0), _frontier(2, -5.0, 0.0)], m, *NO_VISITS)
    assert scorer.calls == 1 and d.frontier_id == 5 and d.step == 0
    np.testing.assert_allclose(d.target, [6.2, 0.0, 0.0])
    # explored away with nothing near its place: a replan
    d = planner.step(2, np.array([2.0, 0, 0]), [_frontier(2, -5.0, 0.0)], m, *NO_VISITS)
    assert scorer.calls == 2 and "gone" in d.reason
