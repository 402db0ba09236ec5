"""A run can grow: more ``--episodes`` on a finished folder appends the new ones, and the result is
record for record the run that asked for all of them at once.

The embedded episode lists are prefix-stable (the first N of N+k generated are the N generated), and
each episode is seeded by its index, so 3 episodes grown to 5 equal 5 run in one go — with the real
environment, agent and offline reasoning, on small settings.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metanav.cli import main
from metanav.config import load_config
from metanav.envs.embedded import make_embedded_episodes
from metanav.evaluation.run.harness import run_evaluation

# wall time and model latency differ between any two runs; the code version differs only if the
# sources change between the runs (not here)
TIMING_FIELDS = ("wall_s", "model_ms", "latency_ms")
SMALL = [
    "sensor.width=64", "sensor.height=64", "sensor.initial_views=3", "agent.max_steps=5",
    "sim.goat_min_subtasks=2", "sim.goat_max_subtasks=2", "sim.min_rooms=4", "sim.max_rooms=5",
    "eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20",
]


def _records(folder: Path) -> list[dict]:
    lines = (folder / "episodes.jsonl").read_text(encoding="utf-8").splitlines()
    records = [json.loads(line) for line in lines]
    for rec in records:
        for key in TIMING_FIELDS:
            rec.pop(key)
    return sorted(records, key=lambda r: (r["episode_index"], r["subtask_index"]))


def _episode_view(ep) -> tuple:
    """What of an episode reaches the agent and the metrics."""
    subtasks = tuple(
        (s.goal_type.value, s.category, s.description, s.question, s.answer, s.target_object_id,
         tuple(tuple(round(float(v), 4) for v in vp) for g in s.goals for vp in g.view_points))
        for s in ep.subtasks
    )
    return (ep.episode_id, ep.scene_id, tuple(ep.start.position.round(4)), tuple(ep.start.rotation.round(4)), subtasks)


@pytest.mark.parametrize("benchmark", ["goat", "ovon", "eqa"])
def test_embedded_episodes_are_prefix_stable(benchmark: str) -> None:
    config = load_config("fast", "metanav", SMALL)
    three = make_embedded_episodes(benchmark, 3, 0, config)
    five = make_embedded_episodes(benchmark, 5, 0, config)
    assert [_episode_view(e) for e in three] == [_episode_view(e) for e in five[:3]]


def test_three_plus_two_episodes_equal_five(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = lambda n: load_config("fast", "metanav", [*SMALL, f"eval.episodes={n}"])
    grown, whole = tmp_path / "grown", tmp_path / "whole"
    run_evaluation(config(3), grown)
    first = (grown / "episodes.jsonl").read_bytes()
    run_evaluation(config(5), grown)  # appends episodes 3 and 4
    assert (grown / "episodes.jsonl").read_bytes().startswith(first)  # nothing recorded was rewritten
    run_evaluation(config(5), whole)
    assert len({r["episode_key"] for r in _records(whole)}) == 5
    assert _records(grown) == _records(whole)
    assert "episodes: 5" in (grown / "config.yaml").read_text()
    # the same command again resumes nothing and says so; fewer episodes are refused, nothing touched
    before = (grown / "episodes.jsonl").read_bytes()
    rc = main(["eval", "--out", str(grown), "--episodes", "4", *SMALL])
    assert rc == 2 and "can grow, not shrink" in capsys.readouterr().err
    assert (grown / "episodes.jsonl").read_bytes() == before
