"""EmbeddedEnv: the Environment protocol, views per step, movement, instructions, bad settings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from metanav.config import load_config
from metanav.envs.base import Environment
from metanav.envs.embedded import EmbeddedEnv, view_offsets_deg
from metanav.geometry import camera_to_world
from metanav.sim.episodes import make_episodes
from metanav.sim.house import House
from metanav.types import Action, GoalType


@pytest.fixture(scope="module")
def env_and_episodes(small_config):
    env = EmbeddedEnv(small_config)
    episodes = make_episodes("goat", 2, 0, small_config)
    env.load_episode(episodes[0])
    return env, episodes


def test_protocol_and_no_house_leaks(env_and_episodes):
    env, _ = env_and_episodes
    assert isinstance(env, Environment)
    public = [getattr(env, n) for n in dir(env) if not n.startswith("_") and not callable(getattr(env, n))]
    assert not any(isinstance(v, House) for v in public)


def test_floor_plan_for_pictures_matches_the_navigable_map(env_and_episodes):
    env, episodes = env_and_episodes
    grid, (x0, z0), res = env.floor_plan()
    start = episodes[0].start.position
    row, col = int((start[2] - z0) // res), int((start[0] - x0) // res)
    assert grid.dtype == bool and res > 0
    assert grid[row, col], "the start pose must lie on a navigable cell of the floor plan"
    assert 0.05 < grid.mean() < 0.95


def test_views_per_step(env_and_episodes, small_config):
    env, _ = env_and_episodes
    s = small_config.sensor
    first = env.observe(first=True)
    later = env.observe()
    assert len(first) == s.initial_views and len(later) == s.views_per_step
    yaws = [math.degrees(o.agent_pose.yaw - env.pose.yaw) for o in later]
    assert np.allclose(sorted((y + 180) % 360 - 180 for y in yaws), sorted(view_offsets_deg(3, s.view_spacing_deg)), atol=1e-6)
    for i, o in enumerate(first):
        assert o.view_index == i and o.semantic is not None and o.rgb.shape == (s.height, s.width, 3)
        expected = camera_to_world(o.agent_pose.position, o.agent_pose.rotation, s.height_m, s.tilt_deg)
        assert np.allclose(o.camera_pose, expected)
        assert o.depth.dtype == np.float32 and (o.depth >= 0).all() and o.depth.max() <= s.max_depth_m
    ids = set(np.unique(np.concatenate([o.semantic.ravel() for o in first]))) - {0}
    cats = env.semantic_categories()
    assert ids and ids <= set(cats)


def test_execute_moves_along_the_shortest_path(env_and_episodes, small_config):
    env, episodes = env_and_episodes
    env.load_episode(episodes[0])
    goal = episodes[0].subtasks[0].goals[0].view_points[0]
    d0 = env.geodesic_distance(env.pose.position, [goal])
    total = 0.0
    for _ in range(4):
        before = env.pose.position.copy()
        result = env.execute(Action.move(goal))
        assert result.distance_moved <= small_config.sensor.max_step_m + 1e-9
        assert result.distance_moved >= np.linalg.norm((result.pose.position - before)[[0, 2]]) - 1e-9
        assert len(result.observations) == small_config.sensor.views_per_step
        total += result.distance_moved
    assert env.path_length_m == pytest.approx(total)
    left = env.geodesic_distance(env.pose.position, [goal])
    assert left == pytest.approx(max(d0 - total, 0.0), abs=0.25)
    look = env.pose.position + np.array([1.0, 0.0, 0.0])  # look_at turns the agent toward a point
    r = env.execute(Action.move(env.pose.position, look_at=look))
    assert math.isclose(r.pose.yaw, -math.pi / 2, abs_tol=1e-6)


def test_instructions(env_and_episodes, small_config):
    env, episodes = env_and_episodes
    for ep in episodes:
        env.load_episode(ep)
        for i, sub in enumerate(ep.subtasks):
            ins = env.instruction(i)
            assert ins.goal_type == sub.goal_type and ins.subtask_index == i
            if sub.goal_type == GoalType.OBJECT:
                assert ins.category == sub.category and sub.category in ins.text
            elif sub.goal_type == GoalType.IMAGE:
                assert ins.category is None and ins.image.shape == (small_config.sim.image_goal_size,) * 2 + (3,)
            else:
                assert ins.text == sub.description
    with pytest.raises(IndexError):
        env.instruction(99)


@pytest.mark.parametrize(
    "override, message",
    [("sensor.width=0", "image size"), ("sensor.height=-4", "image size"), ("sensor.hfov_deg=180", "hfov"),
     ("sensor.hfov_deg=0", "hfov"), ("sensor.views_per_step=0", "views"), ("sensor.max_step_m=0", "max_step")],
)
def test_bad_sensor_settings(override: str, message: str):
    with pytest.raises(ValueError, match=message):
        EmbeddedEnv(load_config("fast", overrides=[override]))


def test_needs_an_episode_and_an_embedded_scene(small_config):
    env = EmbeddedEnv(small_config)
    with pytest.raises(RuntimeError, match="load_episode"):
        env.observe()
    ep = make_episodes("ovon", 1, 0, small_config)[0]
    ep.scene_id = "hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"
    with pytest.raises(ValueError, match="embedded scene id"):
        env.load_episode(ep)


def test_same_episode_same_observations(small_config):
    ep = make_episodes("ovon", 1, 0, small_config)[0]
    runs = []
    for _ in range(2):
        env = EmbeddedEnv(small_config)
        env.load_episode(ep)
        obs = env.observe(first=True) + env.execute(Action.move(ep.subtasks[0].goals[0].view_points[0])).observations
        runs.append(obs)
    for a, b in zip(*runs):
        assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth) and np.array_equal(a.semantic, b.semantic)
