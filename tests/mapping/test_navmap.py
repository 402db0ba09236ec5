"""The 2D navigable map and its planner, on the map built by the scripted walk."""

from __future__ import annotations

import numpy as np
import pytest

from metanav.mapping.navmap import NavigableMap


def test_obstacles_and_explored_floor(walked):
    nav = walked.memory.navmap
    # wall cells are obstacles, the middle of room A is navigable, outside the house nothing is
    assert not nav.is_navigable(np.array([5.0, 0.0, 0.7]))  # divider wall
    i, k = nav.world_to_cell(np.array([5.0, 0.0, 0.7]))
    assert nav.obstacle[i, k]
    assert nav.is_navigable(np.array([2.5, 0.0, 2.0]))
    assert not nav.is_navigable(np.array([-1.0, 0.0, 2.0]))
    assert not nav.is_navigable(np.array([1.25, 0.0, 0.85]))  # under chair 1
    # inflation: a navigable cell within the agent radius of an obstacle is only ever one the
    # agent itself stood on
    assert (nav.navigable & ~nav.inflated).sum() > 1000
    close = np.argwhere(nav.navigable & nav.inflated)
    feet = np.array([nav.world_to_cell(p) for p in walked.memory.footprints])
    for c in close:
        assert np.min(np.linalg.norm(feet - c, axis=1)) * nav.resolution_m <= nav.agent_radius_m + 0.1


def test_path_through_the_doorway(walked):
    nav = walked.memory.navmap
    start, goal = np.array([2.0, 0.0, 1.0]), np.array([7.0, 0.0, 2.8])
    path = nav.plan_path(start, goal)
    assert path is not None and len(path) > 10
    pts = np.asarray(path)
    assert np.linalg.norm(pts[-1][[0, 2]] - goal[[0, 2]]) < 0.15
    for p in pts:
        assert nav.is_navigable(p)
    crossing = pts[(pts[:, 0] > 4.9) & (pts[:, 0] < 5.1)]
    assert len(crossing) and np.all((crossing[:, 2] > 1.5) & (crossing[:, 2] < 2.5))
    length = nav.path_length(start, goal)
    assert length >= np.linalg.norm((goal - start)[[0, 2]]) - 0.2
    d = nav.distances_from(start, [goal, np.array([2.0, 0.0, 1.0]), np.array([-5.0, 0.0, -5.0])])
    assert d[0] == pytest.approx(length, abs=0.3)
    assert d[1] < 0.2
    # far outside: snapped to the nearest navigable cell, never inf for a reachable snap
    assert np.isfinite(d[2])


def test_unreachable_goal_ends_at_the_nearest_reachable_cell():
    explored = np.ones((30, 30), dtype=bool)
    obstacle = np.zeros((30, 30), dtype=bool)
    obstacle[15, :] = True  # a wall splitting the map, no door
    nav = NavigableMap(explored, obstacle, (0.0, 0.0), 0.1, 0.0, 0.18)
    path = nav.plan_path(np.array([0.5, 0.0, 1.5]), np.array([2.5, 0.0, 1.5]))
    assert path is not None and path[-1][0] < 1.5
    d = nav.distances_from(np.array([0.5, 0.0, 1.5]), [np.array([2.5, 0.0, 1.5])])
    assert np.isinf(d[0])
    assert nav.plan_path(np.array([0.5, 0.0, 1.5]), np.array([2.5, 0.0, 1.5]), allow_unknown=True) is not None


def test_bad_points_are_rejected(walked):
    with pytest.raises(ValueError, match="finite"):
        walked.memory.navmap.is_navigable(np.array([np.nan, 0.0, 1.0]))
    with pytest.raises(ValueError):
        NavigableMap(np.ones((3, 3), bool), np.ones((3, 4), bool), (0, 0), 0.1, 0.0, 0.2)
