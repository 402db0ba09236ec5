"""Small pieces of the agent: path stepping, line of sight, the variant configs, input checks."""

from __future__ import annotations

import numpy as np
import pytest

from metanav.agent import VARIANTS, build_agent
from metanav.agent.geometry import line_of_sight, path_reaches, walk_along
from metanav.config import available, load_config
from metanav.mapping.navmap import NavigableMap
from metanav.types import MapObject


def test_walk_along_stops_at_the_step_length() -> None:
    path = [np.array([0.0, 0, 0]), np.array([0.6, 0, 0]), np.array([0.6, 0, 2.0])]
    np.testing.assert_allclose(walk_along(path, 1.0), [0.6, 0, 0.4])
    np.testing.assert_allclose(walk_along(path, 0.3), [0.3, 0, 0])
    np.testing.assert_allclose(walk_along(path, 5.0), [0.6, 0, 2.0])  # the end when shorter
    with pytest.raises(ValueError):
        walk_along([], 1.0)


def test_path_reaches_means_ends_at_the_goal() -> None:
    path = [np.zeros(3), np.array([1.0, 0, 0])]
    assert path_reaches(path, np.array([1.2, 0, 0]), 0.3)
    assert not path_reaches(path, np.array([2.0, 0, 0]), 0.3)  # stopped short (nearest reachable cell)
    assert not path_reaches(None, np.zeros(3), 0.3)


def _navmap_with_wall() -> NavigableMap:
    explored = np.ones((40, 40), dtype=bool)
    obstacle = np.zeros((40, 40), dtype=bool)
    obstacle[20, 5:35] = True  # a wall along z at x = 2.0..2.1
    return NavigableMap(explored, obstacle, (0.0, 0.0), 0.1, 0.0, 0.18)


def _obj(x0: float, z0: float, x1: float, z1: float) -> MapObject:
    return MapObject(1, "bed", 0.9, np.array([(x0 + x1) / 2, 0.5, (z0 + z1) / 2]),
                     np.array([x0, 0.0, z0]), np.array([x1, 1.0, z1]))


def test_line_of_sight_on_the_agent_map() -> None:
    nav = _navmap_with_wall()
    bed = _obj(2.8, 1.5, 3.4, 2.5)
    assert line_of_sight(nav, np.array([3.0, 0, 0.5]), bed)  # same side of the wall
    assert not line_of_sight(nav, np.array([1.0, 0, 2.0]), bed)  # the wall is in between


def test_every_variant_has_a_yaml_and_builds(tmp_path) -> None:
    assert set(VARIANTS) <= set(available("agents"))
    expectations = {
        "metanav": ("utility", 3, True),
        "greedy-vlm": ("greedy", 3, True),
        "stepwise-vlm": ("greedy", 1, False),
        "nearest-frontier": ("nearest", 3, False),
        "random-frontier": ("random", 3, False),
        "no-reflection": ("utility", 3, False),
    }
    for name, (selection, n_replan, reflection) in expectations.items():
        cfg = load_config("fast", name)
        assert (cfg.planner.selection, cfg.planner.replan_interval, cfg.reflection.enabled) == (
            selection, n_replan, reflection), name
    assert load_config("fast", "no-summary").reflection.summarize is False
    assert load_config("fast", "no-episodic-memory").reflection.episodic_memory is False
    assert load_config("fast", "no-spatial-memory").agent.spatial_memory is False
    # sweeps are overrides
    swept = load_config("fast", "metanav", ["planner.replan_interval=5", "reflection.buffer_size=50"])
    assert (swept.planner.replan_interval, swept.reflection.buffer_size) == (5, 50)


class _NoBackend:
    pass


def test_build_agent_rejects_bad_parts() -> None:
    cfg = load_config("fast", "metanav")
    with pytest.raises(ValueError, match="perception"):
        build_agent(cfg, None, _NoBackend())
    with pytest.raises(TypeError, match="detect"):
        build_agent(cfg, object(), _NoBackend())

    class _Perception:
        def detect(self, observation):
            return []

    with pytest.raises(TypeError, match="score_frontiers"):
        build_agent(cfg, _Perception(), _NoBackend())


def test_bad_agent_settings_are_rejected() -> None:
    from metanav.reasoning import build_backend

    class _Perception:
        def detect(self, observation):
            return []

    backend = build_backend(load_config("fast").reasoning)
    for override, match in [("planner.selection=best", "selection"), ("agent.max_steps=0", "max_steps"),
                            ("planner.replan_interval=0", "replan_interval"), ("reflection.buffer_size=0", "buffer_size")]:
        with pytest.raises(ValueError, match=match):
            build_agent(load_config("fast", "metanav", [override]), _Perception(), backend)


def test_act_and_reset_check_their_inputs() -> None:
    from metanav.reasoning import build_backend
    from metanav.types import GoalType, Instruction

    class _Perception:
        def detect(self, observation):
            return []

    cfg = load_config("fast", "metanav")
    agent = build_agent(cfg, _Perception(), build_backend(cfg.reasoning))
    with pytest.raises(RuntimeError, match="reset"):
        agent.act([])
    with pytest.raises(TypeError, match="Instruction"):
        agent.reset("find the bed", new_episode=True)  # type: ignore[arg-type]
    agent.reset(Instruction(GoalType.OBJECT, "Find the bed.", category="bed"), new_episode=True)
    with pytest.raises(ValueError, match="at least one observation"):
        agent.act([])
    with pytest.raises(TypeError, match="Observation"):
        agent.act(["not an observation"])  # type: ignore[list-item]
