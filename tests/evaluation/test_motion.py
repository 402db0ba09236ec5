"""Path length from the path actually walked (a step that turns a corner), and the two motion
conventions: shortest-path (the default, routes around walls) and agent-path (follows the agent's
own plan and stops at the first collision)."""

from __future__ import annotations

import evalfakes as F
import numpy as np
import pytest

from metanav.config import load_config
from metanav.envs.embedded import EmbeddedEnv, make_embedded_episodes
from metanav.evaluation.run.runner import run_episode
from metanav.evaluation.scoring import metrics
from metanav.types import Action, Pose, StepResult

SMALL = ["sensor.width=32", "sensor.height=32", "sim.goat_min_subtasks=1", "sim.goat_max_subtasks=1"]


class CornerEnv(F.FakeEnv):
    """Walks every move as an L: first along x, then along z (a corridor corner), up to max_step_m."""

    def execute(self, action: Action) -> StepResult:
        p = self._pose.position.copy()
        t = np.asarray(action.target, dtype=np.float64)
        corner = np.array([t[0], 0.0, p[2]])
        legs = [(p, corner), (corner, np.array([t[0], 0.0, t[2]]))]
        left, walked, pos = self.max_step_m, 0.0, p
        for a, b in legs:
            seg = float(np.linalg.norm(b - a))
            take = min(seg, left)
            if seg > 0:
                pos = a + (b - a) * (take / seg)
            walked += take
            left -= take
        self._pose = Pose(pos, self._pose.rotation)
        return StepResult(observations=[], pose=self._pose, distance_moved=walked)


def test_spl_uses_the_walked_path_of_a_step_that_turns_a_corner():
    config = load_config("fast", "metanav", ["eval.bootstrap_samples=50"])
    episode = F.goat_episode(0, [(4.0, 5.0)])  # start (1, 1): straight line 5 m, the L walks 3 + 4 m
    (rec,) = run_episode(CornerEnv(max_step_m=10.0), F.StandInAgent(), episode, config)
    assert rec.steps == 1 and rec.success
    assert metrics.path_length(rec.trajectory) == pytest.approx(5.0)  # the chord between step ends
    assert rec.path_length_m == pytest.approx(7.0)  # what the environment walked
    assert rec.spl == pytest.approx(5.0 / 7.0)
    assert rec.protocols["paper"]["spl"] == pytest.approx(5.0 / 7.0)


def _house(motion: str = "shortest-path"):
    config = load_config("fast", "metanav", [*SMALL, f"env.motion={motion}"])
    env = EmbeddedEnv(config)
    env.load_episode(make_embedded_episodes("goat", 1, 7, config)[0])
    return env, env._world.navmap  # the test inspects the true map; the agent never gets it


def _wall_pair(nav):
    """Two navigable points 2–4 m apart whose straight segment crosses a blocked cell, both reachable."""
    pts = nav.navigable_points()[::7]
    rng = np.random.default_rng(3)
    for _ in range(5000):
        a, b = pts[rng.integers(len(pts))], pts[rng.integers(len(pts))]
        d = float(np.linalg.norm((a - b)[[0, 2]]))
        if 2.0 < d < 4.0 and not nav.segment_clear(a, b) and np.isfinite(nav.geodesic_distance(a, [b])):
            return a, b
    raise AssertionError("no wall between two nearby navigable points in this house")


def _corner_start(nav):
    """A start whose true shortest path toward a goal turns a corner within its first metre."""
    pts = nav.navigable_points()[::5]
    rng = np.random.default_rng(5)
    for _ in range(5000):
        a, b = pts[rng.integers(len(pts))], pts[rng.integers(len(pts))]
        path = nav.shortest_path(a, b)
        if path is None or len(path) < 3:
            continue
        first, second = path[1] - path[0], path[2] - path[1]
        l1, l2 = np.linalg.norm(first[[0, 2]]), np.linalg.norm(second[[0, 2]])
        if 0.2 < l1 < 0.7 and l2 > 0.5 and np.dot(first[[0, 2]], second[[0, 2]]) / (l1 * l2) < 0.8:
            return a, b
    raise AssertionError("no corner within a metre of a start in this house")


def test_a_shortest_path_step_around_a_corner_reports_its_polyline():
    env, nav = _house()
    a, b = _corner_start(nav)
    env._position = a.copy()
    result = env.execute(Action.move(b))
    chord = float(np.linalg.norm((result.pose.position - a)[[0, 2]]))
    assert result.distance_moved == pytest.approx(1.0, abs=1e-6)  # a full 1 m step along the route
    assert result.distance_moved > chord + 1e-3  # the route bends: the walked path exceeds the chord


def test_agent_path_stops_at_the_first_collision():
    env, nav = _house("agent-path")
    a, b = _wall_pair(nav)
    straight = float(np.linalg.norm((b - a)[[0, 2]]))
    new_pos, moved, blocked = nav.follow_path(a, [b], 10.0)
    assert blocked and 0.0 <= moved < straight
    assert nav.is_navigable(new_pos)
    direction = (b - a)[[0, 2]] / straight  # it stayed on the planned line
    assert np.allclose((new_pos - a)[[0, 2]], direction * moved, atol=1e-6)
    # a clear plan is walked as given, up to the step length
    clear_end, clear_moved, clear_blocked = nav.follow_path(a, [a], 1.0)
    assert not clear_blocked and clear_moved == 0.0 and np.allclose(clear_end, a)
    # through the environment: the agent's plan is walked, a missing plan is the straight line
    env._position = a.copy()
    result = env.execute(Action.move(b, path=[b]))
    assert result.blocked and result.distance_moved == pytest.approx(min(moved, 1.0), abs=1e-6)
    env._position = a.copy()
    assert env.execute(Action.move(b)).distance_moved == pytest.approx(min(moved, 1.0), abs=1e-6)


def test_unknown_motion_is_refused():
    with pytest.raises(ValueError, match="shortest-path, agent-path"):
        EmbeddedEnv(load_config("fast", "metanav", [*SMALL, "env.motion=teleport"]))
