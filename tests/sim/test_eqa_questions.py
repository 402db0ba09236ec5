"""Embedded EQA questions: answers true to the house, balanced per template, states drawn by pixels."""

from __future__ import annotations

import re
from collections import Counter, defaultdict

import numpy as np
import pytest

from metanav.sim.episodes import generate_benchmark
from metanav.sim.eqa_questions import CATEGORY_SHARES, STATE_PHRASES, TEMPLATES, AnswerBalancer
from metanav.sim.house import seed_from_scene_id
from metanav.sim.meshes import object_mesh
from metanav.sim.states import STATEFUL, apply_state, object_state
from metanav.sim.world import world_for_config


@pytest.fixture(scope="module")
def items(small_config):
    data = generate_benchmark("eqa", 45, 0, small_config)
    return [item for content in data.values() for item in content]


def test_answers_follow_the_house(items, small_config):
    checked = Counter()
    for item in items:
        house = world_for_config(seed_from_scene_id(item["scene_id"]), small_config).house
        obj = next((o for o in house.objects if o.object_id == item["object_id"]), None)
        q, a, t = item["question"], item["answer"], item["template"]
        assert t in TEMPLATES and item["category"] == TEMPLATES[t]
        if t == "what_color":
            assert a == obj.color
        elif t == "where_is":
            assert a == f"In the {house.rooms[obj.room_id].room_type}"
        elif t == "is_color":
            assert a == ("yes" if q.endswith(f" {obj.color}?") else "no")
        elif t == "is_state":
            state = object_state(house.seed, obj.instance_id, obj.category)
            assert a == ("yes" if q.endswith(f" {STATE_PHRASES[state]}?") else "no")
        elif t == "which_state":
            assert a.lower() == STATE_PHRASES[object_state(house.seed, obj.instance_id, obj.category)]
        elif t == "how_many_in_house":
            assert int(a) == len(house.objects_of(item["class"]))
        elif t == "is_there_in_room":
            room = re.search(r" in the (.+)\?$", q).group(1)
            here = [o for o in house.objects if o.category == item["class"] and house.rooms[o.room_id].room_type == room]
            assert a == ("yes" if here else "no")
        elif t == "how_many_rooms":
            kind = item["class"]
            assert int(a) == sum(r.room_type == kind for r in house.rooms)
        checked[t] += 1
    assert len(checked) >= 8, checked  # most templates appear in 45 questions


def test_categories_follow_aeqa_shares(items):
    counts = Counter(item["category"] for item in items)
    assert set(counts) <= set(CATEGORY_SHARES)
    assert len(counts) >= 6
    share = {c: counts[c] / len(items) for c in counts}
    assert max(share.values()) <= 0.35  # no category dominates (A-EQA's largest is 19%)


def test_yes_no_templates_are_balanced(items):
    answers: dict[str, Counter] = defaultdict(Counter)
    for item in items:
        if item["answer"] in ("yes", "no"):
            answers[item["template"]][item["answer"]] += 1
    total = Counter()
    for counts in answers.values():
        total.update(counts)
    assert total["yes"] >= 8 and total["no"] >= 8
    assert abs(total["yes"] - total["no"]) <= 0.25 * (total["yes"] + total["no"]), total


def test_balancer_cycles_answer_classes():
    balancer = AnswerBalancer(house_seed=7)
    seen = []
    for _ in range(4):
        seen.append(balancer.want("t", ("yes", "no")))
        balancer.made("t")
    assert Counter(seen) == Counter({"yes": 2, "no": 2})
    other = AnswerBalancer(house_seed=8)
    assert other.want("t", ("yes", "no")) != AnswerBalancer(house_seed=7).want("t", ("yes", "no"))


def test_states_recolour_and_keep_geometry(small_world, monkeypatch):
    from metanav.sim import meshes

    monkeypatch.setattr(meshes, "object_state", lambda *args: None)  # the parts as drawn without a state
    house = small_world.house
    stateful = [o for o in house.objects if o.category in STATEFUL]
    assert stateful, "the test house has no object with a state"
    for obj in stateful:
        spec = STATEFUL[obj.category]
        parts = house.vocabulary.recipes[house.vocabulary.category(obj.category).recipe]
        base = object_mesh(obj, house)
        drawn = [apply_state(obj.category, s, [p.center for p in parts], base) for s in spec.states]
        for a, b in zip(*drawn):
            assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])  # same vertices and faces
        colors = [np.concatenate([np.broadcast_to(np.asarray(c, float), (len(f), 3)) for _, f, c in d]) for d in drawn]
        assert np.abs(colors[0] - colors[1]).max() > 60  # the two states look different


def test_states_are_both_drawn():
    seen = defaultdict(set)
    for iid in range(200):
        for cat in STATEFUL:
            seen[cat].add(object_state(5, iid, cat))
    assert all(len(v) == 2 for v in seen.values())
    assert object_state(5, 1, "sofa") is None
