"""Every drawer holds for every shape a run's records can take (hypothesis).

Generated episodes chain their subtasks the way GOAT's do — each trajectory begins where the last
one ended — and include what real runs produce at default settings sooner or later: a subtask of
zero steps (its goal already reached where the previous one stopped) at the start, middle or end,
a one-point or empty trajectory, an episode of one subtask, NaN or missing coordinates, positions
kilometres away, reflections with odd Avoid regions. The episode map, the video (GIF and the page's
frames) and the run page must draw all of them, and mark each subtask's start where it started.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from metanav.agent.base import AgentReport, MapSnapshot
from metanav.evaluation.records import SubtaskRecord
from metanav.types import Episode, FrontierRegion, GoalInstance, GoalType, Pose, Subtask
from metanav.viz.html.run_page import build_run_data, write_run_page
from metanav.viz.topdown import chain_trajectory, draw_episode_map
from metanav.viz.video import EpisodeRecorder

FAR = 2.0e3  # metres: a position far outside any house
SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

coordinate = st.one_of(
    st.floats(-10.0, 10.0, allow_nan=False),
    st.sampled_from([math.nan, math.inf, -FAR, FAR]),
)
odd_point = st.one_of(st.lists(coordinate, min_size=3, max_size=3), st.just(None), st.just([1.0]))


@st.composite
def episodes(draw: Any) -> tuple[Episode, list[SubtaskRecord]]:
    """An episode and its chained records; each subtask makes 0-5 steps, some points are odd."""
    n = draw(st.integers(1, 5))
    here = [draw(st.floats(0.0, 9.0)), 0.0, draw(st.floats(0.0, 9.0))]
    subtasks, records = [], []
    for k in range(n):
        steps = draw(st.integers(0, 5))
        trajectory: list[Any] = [list(here)]
        for _ in range(steps):
            here = [here[0] + draw(st.floats(-1.0, 1.0)), 0.0, here[2] + draw(st.floats(-1.0, 1.0))]
            trajectory.append(list(here))
        if draw(st.booleans()):  # an odd point somewhere (NaN, far away, missing) — never the chain's start
            trajectory.insert(draw(st.integers(1, len(trajectory))), draw(odd_point))
        if k == 0 and draw(st.integers(0, 5)) == 0:
            trajectory = []  # nothing recorded at all
        goal = draw(st.lists(coordinate, min_size=3, max_size=3))
        subtasks.append(Subtask(goal_type=GoalType.OBJECT, category=f"thing{k}", goals=[
            GoalInstance(object_id=f"o{k}", category=f"thing{k}", position=np.array(goal),
                         view_points=[np.array(goal), np.array([goal[0], 0.0, goal[2] + 0.5])])]))
        reflections = [{"avoid_regions": draw(st.lists(st.lists(coordinate, min_size=3, max_size=3), max_size=2)),
                        "try_frontier_ids": [1, 99], "step": steps}] if draw(st.booleans()) else []
        records.append(SubtaskRecord(
            episode_key="s|e", episode_index=0, episode_id="e", scene_id="s", benchmark="goat", subtask_index=k,
            num_subtasks=n, goal_type="object", category=f"thing{k}", instruction=f"find thing{k}",
            success=draw(st.sampled_from([True, False, None])), spl=0.0, distance_to_goal_m=None,
            shortest_path_m=None, path_length_m=0.0, steps=steps, stopped=draw(st.booleans()), revisit_rate=0.0,
            oscillations=0, path_redundancy=None, trajectory=trajectory,
            reflection_points=[draw(odd_point)] if reflections else [], reflections=reflections,
        ))
    episode = Episode(episode_id="e", scene_id="s", benchmark="goat", start=Pose.from_yaw([1.0, 0.0, 1.0], 0.0),
                      subtasks=subtasks)
    return episode, records


def _snapshot(odd: bool) -> MapSnapshot:
    occupancy = np.zeros((20, 20), dtype=np.int8)
    occupancy[:, 0] = 1
    centroid = np.array([math.nan if odd else 5.0, 0.0, 5.0])
    frontier = FrontierRegion(region_id=1, centroid=centroid, extent_min=centroid - 0.5, extent_max=centroid + 0.5,
                              num_voxels=4, approach_point=centroid)
    return MapSnapshot(frontiers=[frontier], objects=[], occupancy=occupancy, origin_xz=(0.0, 0.0), resolution_m=0.5)


def _is_placeable(point: Any) -> bool:
    try:
        return len(point) >= 3 and all(math.isfinite(float(v)) for v in point[:3])
    except TypeError:
        return False


def test_a_subtask_of_zero_steps_at_the_end_starts_at_the_last_point():
    a = SubtaskRecord(episode_key="s|e", episode_index=0, episode_id="e", scene_id="s", benchmark="goat",
                      subtask_index=0, num_subtasks=2, goal_type="object", category="a", instruction="",
                      success=True, spl=1.0, distance_to_goal_m=0.0, shortest_path_m=1.0, path_length_m=1.0,
                      steps=2, stopped=True, revisit_rate=0.0, oscillations=0, path_redundancy=1.0,
                      trajectory=[[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    b = SubtaskRecord(**{**a.__dict__, "subtask_index": 1, "steps": 0, "trajectory": [[2, 0, 0]]})
    points, starts = chain_trajectory([a, b])
    assert len(points) == 3 and starts == [0, 2]  # subtask 2 starts at the path's last point, not past it


@SETTINGS
@given(episodes(), st.booleans(), st.booleans())
def test_the_episode_map_draws_every_record_shape(tmp_path, case, odd_snapshot, with_plan):
    episode, records = case
    points, starts = chain_trajectory(records)
    assert len(starts) == len(records)
    assert all(s is None or 0 <= s < len(points) for s in starts)
    assert np.isfinite(points).all()
    plan = (np.ones((20, 20), dtype=bool), (0.0, 0.0), 0.5) if with_plan else None
    path = draw_episode_map(tmp_path / "map.png", episode, records, _snapshot(odd_snapshot), floor_plan=plan)
    assert Image.open(path).size[0] > 100


class _Agent:
    """What the recorder asks of an agent: its map and its report."""

    def __init__(self, odd: bool) -> None:
        self.map = _snapshot(odd)
        self.reported = AgentReport()

    def snapshot(self) -> MapSnapshot:
        return self.map

    def report(self) -> AgentReport:
        return self.reported


@SETTINGS
@given(episodes(), st.booleans())
def test_the_video_and_its_frames_draw_every_record_shape(tmp_path, case, odd_snapshot):
    episode, records = case
    recorder = EpisodeRecorder([[g.position for g in s.goals] for s in episode.subtasks])
    agent = _Agent(odd_snapshot)
    for rec in records:
        for k in range(len(rec.trajectory)):
            view = np.full((24, 24, 3), 40 * k % 255, dtype=np.uint8)
            observation = type("View", (), {"view_index": 0, "rgb": view})()
            recorder.on_step(rec.subtask_index, [observation], agent, [np.asarray(p if _is_placeable(p)
                             else [math.nan] * 3, dtype=np.float64) for p in rec.trajectory[: k + 1]])
        recorder.on_step(rec.subtask_index, [], agent, [])  # a step with no view and no trajectory yet
    gif = recorder.write(tmp_path / "ep.gif", instructions=[r.instruction for r in records])
    assert gif is not None and Image.open(gif).n_frames >= 1
    assert recorder.write_frames(tmp_path / "frames")


@SETTINGS
@given(episodes())
def test_the_run_page_draws_every_record_shape(tmp_path, case):
    _, records = case
    stored = [SubtaskRecord.from_dict(r.to_dict()) for r in records]  # the page reads the log: JSON has no NaN
    data = build_run_data(tmp_path, {"benchmark": "goat"}, stored)
    for item, rec in zip(data["subtasks"], stored):
        assert len(item["trajectory"]) == sum(_is_placeable(p) for p in rec.trajectory)
    assert write_run_page(tmp_path, {"benchmark": "goat", "agent": "metanav"}, stored).is_file()
