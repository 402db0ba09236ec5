"""House generation: determinism, structure (rooms, doors, walls), objects and their attributes."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from metanav.sim.config import SimConfig
from metanav.sim.house import generate_house, scene_id_for_seed, seed_from_scene_id
from metanav.sim.meshes import build_scene_mesh
from metanav.sim.vocabulary import load_vocabulary


def _signature(house) -> list:
    rooms = [(r.room_type, r.x0, r.z0, r.x1, r.z1) for r in house.rooms]
    doors = [(d.orient, d.coord, round(d.center, 6), d.width) for d in house.doors]
    objs = [(o.category, o.color, o.material, o.size_label, tuple(np.round(o.position, 6))) for o in house.objects]
    return [rooms, doors, objs]


def test_same_seed_same_house_and_mesh():
    a, b = generate_house(7), generate_house(7)
    assert _signature(a) == _signature(b)
    ma, mb = build_scene_mesh(a), build_scene_mesh(b)
    assert np.array_equal(ma.vertices, mb.vertices) and np.array_equal(ma.instance, mb.instance)
    assert np.array_equal(ma.color, mb.color)


def test_different_seeds_differ():
    sigs = [_signature(generate_house(s)) for s in range(4)]
    for x, y in itertools.combinations(sigs, 2):
        assert x != y


def test_vocabulary_size_synonyms_and_priors():
    vocab = load_vocabulary()
    assert len(vocab.categories) >= 60
    assert vocab.canonical("couch") == "sofa" and vocab.canonical("Television") == "tv"
    assert vocab.canonical("fridge") == "refrigerator"
    assert "bathroom" in vocab.category("toilet").rooms and "kitchen" in vocab.category("refrigerator").rooms
    recipes = {vocab.category(c).recipe for c in vocab.categories}
    assert len(recipes) >= 40  # categories differ in shape, not only in name
    assert all(len(vocab.recipes[r]) >= 1 for r in recipes)
    assert sum(len(vocab.recipes[r]) >= 3 for r in recipes) >= 30  # built from several primitives


@pytest.mark.parametrize("seed", [0, 1, 2, 5])
def test_structure(seed: int):
    cfg = SimConfig()
    house = generate_house(seed, cfg)
    typed = [r for r in house.rooms if not r.is_corridor]
    assert cfg.min_rooms <= len(typed) <= cfg.max_rooms
    assert any(r.is_corridor for r in house.rooms)
    assert 60 <= house.area_m2 <= 350
    assert len(house.walls) > len(house.rooms)
    # rectangles never overlap; every door lies on the boundary both rooms share
    for a, b in itertools.combinations(house.rooms, 2):
        assert not a.overlaps(b)
    for d in house.doors:
        p = d.position
        for rid in d.rooms:
            r = house.rooms[rid]
            assert r.x0 - 1e-6 <= p[0] <= r.x1 + 1e-6 and r.z0 - 1e-6 <= p[2] <= r.z1 + 1e-6
    # walls have the configured thickness and height (lintels reach the ceiling from door height)
    for w in house.walls:
        size = w.hi - w.lo
        assert min(size[0], size[2]) == pytest.approx(cfg.wall_thickness_m)
        assert w.hi[1] == pytest.approx(cfg.wall_height_m)


def test_objects_attributes_and_no_overlap():
    house = generate_house(2)
    vocab = house.vocabulary
    counts: dict[str, int] = {}
    for o in house.objects:
        assert o.instance_id > 0 and o.color in vocab.category(o.category).colors
        assert o.material in vocab.category(o.category).materials and o.size_label in ("small", "medium", "large")
        counts[o.category] = counts.get(o.category, 0) + 1
    assert len(counts) >= 25
    assert sum(n >= 2 for n in counts.values()) >= 5  # several instances: "which one" matters
    ids = [o.instance_id for o in house.objects]
    assert len(set(ids)) == len(ids)
    for a, b in itertools.combinations(house.objects, 2):
        related = a.parent == b.instance_id or b.parent == a.instance_id or a.parent == b.parent and a.parent is not None
        walkable = vocab.category(a.category).walkable or vocab.category(b.category).walkable
        if not related and not walkable:
            assert not a.aabb.overlaps(b.aabb, margin=-0.01), (a.object_id, b.object_id)


def test_room_priors_mostly_hold():
    held = total = 0
    for seed in range(6):
        house = generate_house(seed)
        for o in house.objects:
            total += 1
            held += house.rooms[o.room_id].room_type in house.vocabulary.category(o.category).rooms or o.parent is not None
    assert 0.85 <= held / total < 1.0  # priors usually hold, sometimes not


def test_scene_ids_and_bad_seeds():
    assert scene_id_for_seed(42) == "embedded/seed-00042"
    assert seed_from_scene_id("embedded/seed-00042") == 42
    with pytest.raises(ValueError, match="embedded scene id"):
        seed_from_scene_id("hm3d/val/x.basis.glb")
    with pytest.raises(ValueError, match="seed"):
        generate_house(-1)
    with pytest.raises(ValueError, match="min_rooms"):
        generate_house(0, SimConfig(min_rooms=5, max_rooms=3))
