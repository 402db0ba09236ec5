"""Embedded episodes: real file formats, reachable goals, determinism, round trip through the loaders."""

from __future__ import annotations

import gzip
import json
import math

import numpy as np
import pytest

from metanav.benchmarks.aeqa import load_aeqa
from metanav.benchmarks.goat import load_goat
from metanav.benchmarks.ovon import load_ovon
from metanav.config import ConfigError, load_config
from metanav.sim.episodes import (
    generate_benchmark,
    make_episodes,
    read_episode_file,
    write_benchmark,
)
from metanav.sim.house import seed_from_scene_id
from metanav.sim.world import world_for_config
from metanav.types import GoalType


@pytest.fixture(scope="module")
def goat_data(small_config):
    return generate_benchmark("goat", 3, 0, small_config)


def test_goat_content_has_the_real_shape(goat_data, shared_benchmarks):
    with gzip.open(shared_benchmarks / "goat_bench/val_unseen/content/DYehNKdT76V.json.gz") as fh:
        real = json.load(fh)
    (basename, content), = goat_data.items()
    assert basename == "seed-00000" and set(content) == set(real)
    ep, real_ep = content["episodes"][0], real["episodes"][0]
    assert set(real_ep) <= set(ep) and len(ep["start_rotation"]) == 4
    real_goal = next(iter(real["goals"].values()))[0]
    for key, instances in content["goals"].items():
        assert key.startswith("seed-00000_")
        for g in instances:
            assert set(real_goal) - {"image_goals"} <= set(g) and g["view_points"]
            assert set(g["view_points"][0]) == {"agent_state", "iou"}
            assert len(g["lang_desc"].split(" ")) <= 55
            for ig in g.get("image_goals", []):
                assert set(ig) == {"position", "rotation", "hfov", "image_dimensions", "frame_coverage", "object_coverage"}
    for e in content["episodes"]:
        assert 5 <= len(e["tasks"]) <= 6
        for task in e["tasks"]:
            assert task[1] in ("object", "description", "image")
            goals = content["goals"][f"seed-00000_{task[0]}"]
            if task[1] != "object":
                target = next(g for g in goals if g["object_id"] == task[2])
                if task[1] == "description":  # the description tells this instance from the others
                    assert [g["lang_desc"] for g in goals].count(target["lang_desc"]) == 1
                if task[1] == "image":
                    assert 0 <= task[3] < len(target["image_goals"])
    kinds = {t[1] for e in content["episodes"] for t in e["tasks"]}
    assert kinds == {"object", "description", "image"}


def _check_reachable(episodes, config):
    for ep in episodes:
        nav = world_for_config(seed_from_scene_id(ep.scene_id), config).navmap
        start = ep.start.position
        assert nav.is_navigable(start)
        from_start = nav.distance_field([start])  # one field: every view point's distance from the start
        for sub in ep.subtasks:
            points = [vp for goal in sub.goals for vp in goal.view_points]
            if not points:
                continue
            assert all(nav.is_navigable(vp) and math.isfinite(from_start[nav.to_cell(vp)]) for vp in points)
            d = nav.geodesic_distance(start, points)
            straight = min(np.hypot(*(vp - start)[[0, 2]]) for vp in points)
            assert math.isfinite(d) and d >= straight - 1e-9


@pytest.mark.parametrize("benchmark", ["goat", "ovon", "ovon_synonyms", "eqa"])
def test_episodes_reachable_deterministic_and_seed_dependent(benchmark, small_config):
    a = make_episodes(benchmark, 4, 1, small_config)
    assert len(a) == 4 and len({e.scene_id for e in a}) == 2  # 3 per house: two houses
    _check_reachable(a, small_config)
    same = json.dumps(generate_benchmark(benchmark, 4, 1, small_config), sort_keys=True)
    again = json.dumps(generate_benchmark(benchmark, 4, 1, small_config), sort_keys=True)
    other = json.dumps(generate_benchmark(benchmark, 4, 2, small_config), sort_keys=True)
    assert same == again and same != other
    assert [e.episode_id for e in make_episodes(benchmark, 4, 1, small_config)] == [e.episode_id for e in a]


def test_ovon_synonyms_ask_for_a_synonym(small_config):
    world = world_for_config(0, small_config)
    vocab = world.house.vocabulary
    for ep in make_episodes("ovon_synonyms", 3, 0, small_config):
        asked = ep.subtasks[0].category
        canonical = vocab.canonical(asked)
        assert canonical is not None and canonical != asked
        ids = {g.object_id for g in ep.subtasks[0].goals}
        assert ids == {o.object_id for o in world.house.objects if o.category == canonical and o.object_id in ids}
        assert ep.info["geodesic_distance"] >= ep.info["euclidean_distance"] - 1e-6


def test_eqa_episodes_parse_with_answers_and_reference_paths(small_config):
    """Template-by-template truth is checked in test_eqa_questions.py; here the parsed episodes."""
    eps = make_episodes("eqa", 6, 0, small_config) + make_episodes("eqa", 6, 4, small_config)
    kinds = set()
    for ep in eps:
        sub = ep.subtasks[0]
        kinds.add(" ".join(sub.question.split(" ")[:2]))
        assert sub.goal_type == GoalType.QUESTION and sub.question and sub.answer
        assert ep.reference_path_length is not None and ep.reference_path_length > 0
    assert len(kinds) >= 3  # several kinds of question


def test_description_and_image_goals_name_one_instance(small_config):
    from metanav.envs.embedded import EmbeddedEnv
    from metanav.sim.goals import render_image_goal

    eps = make_episodes("goat", 3, 0, small_config)
    world = world_for_config(0, small_config)
    iid = {o.object_id: o.instance_id for o in world.house.objects}
    seen_image = 0
    for ep in eps:
        for sub in ep.subtasks:
            if sub.goal_type in (GoalType.DESCRIPTION, GoalType.IMAGE):
                assert len(sub.goals) == 1 and sub.goals[0].object_id == sub.target_object_id
            if sub.goal_type == GoalType.IMAGE:
                _, inst = render_image_goal(world, sub.image_goal)
                assert np.mean(inst == iid[sub.target_object_id]) >= 0.01  # the image shows the target
                seen_image += 1
            if sub.goal_type == GoalType.OBJECT:
                assert {g.object_id for g in sub.goals} == {o.object_id for o in world.house.objects
                                                            if o.category == sub.category and g_has_vp(sub, o.object_id)}
    assert seen_image >= 1
    env = EmbeddedEnv(small_config)
    env.load_episode(eps[0])
    assert env.semantic_categories()[1] == world.house.objects[0].category


def g_has_vp(sub, object_id: str) -> bool:
    return any(g.object_id == object_id and g.view_points for g in sub.goals)


def test_written_files_round_trip_through_the_loaders(tmp_path, small_config):
    for bench, loader in (("goat", load_goat), ("ovon", load_ovon), ("eqa", load_aeqa)):
        out = tmp_path / bench
        paths = write_benchmark(bench, 4, 5, small_config, out)
        assert all(p.name.endswith(".json.gz") for p in paths)
        loaded = loader(paths[0]) if bench == "eqa" else loader(out)
        made = make_episodes(bench, 4, 5, small_config)
        assert [e.episode_id for e in loaded] == [e.episode_id for e in made]
        for x, y in zip(loaded, made):
            assert x.scene_id == y.scene_id and np.allclose(x.start.position, y.start.position)
            assert [s.goal_type for s in x.subtasks] == [s.goal_type for s in y.subtasks]
            assert [s.category for s in x.subtasks] == [s.category for s in y.subtasks]
            assert x.reference_path_length == y.reference_path_length


def test_bad_episode_input(tmp_path, small_config):
    bad = tmp_path / "broken.json.gz"
    with gzip.open(bad, "wt") as fh:
        fh.write("{not json")
    with pytest.raises(ValueError, match="broken.json.gz"):
        read_episode_file("goat", bad)
    content = generate_benchmark("goat", 1, 0, small_config)["seed-00000"]
    del content["episodes"][0]["start_position"]
    missing = tmp_path / "missing.json"
    missing.write_text(json.dumps(content))
    with pytest.raises(ValueError, match="start_position"):
        read_episode_file("goat", missing)
    with pytest.raises(ValueError, match="unknown embedded benchmark"):
        make_episodes("objectnav", 1, 0, small_config)
    with pytest.raises(ValueError, match="positive"):
        make_episodes("goat", 0, 0, small_config)
    with pytest.raises(ValueError, match="seed"):
        make_episodes("goat", 1, -3, small_config)
    with pytest.raises(ConfigError, match="unknown preset"):
        load_config("no-such-preset")
