"""D1's fast paths give bit for bit what the general library calls they replace give.

Each test compares a fast path with the call it replaced, on many random inputs (shapes, ties and
edge cases included), so a change that alters a single bit fails here.
"""

from __future__ import annotations

import copy

import numpy as np
from scipy import ndimage

from metanav.mapping import SpatialMemory
from metanav.mapping.frontiers import _EIGHT, _UnexploredPockets, dilate8
from metanav.mapping.navmap import NavigableMap, dilate, disk
from metanav.mapping.semantic_map import _pack, keys_to_points, robust_box, union_keys, voxel_keys


def test_robust_box_equals_numpy_percentiles():
    rng = np.random.default_rng(3)
    for trial in range(400):
        n = int(rng.integers(20, 3500))
        if trial % 2:  # object points: voxel centres, many ties per axis
            pts = keys_to_points(voxel_keys(rng.normal(size=(n, 3)) * rng.uniform(0.1, 3.0), 0.05), 0.05)
            if len(pts) < 20:
                continue
        else:
            pts = rng.normal(size=(n, 3)) * 10.0
        lo, hi = robust_box(pts)
        ref = np.percentile(pts, [1, 99], axis=0)
        assert np.array_equal(lo, ref[0]) and np.array_equal(hi, ref[1])


def test_union_and_voxel_keys_equal_numpy():
    rng = np.random.default_rng(4)
    for _ in range(300):
        a = np.unique(rng.integers(-(1 << 40), 1 << 40, int(rng.integers(0, 300))) & ~0xFF)
        b = np.unique(np.concatenate([a[: len(a) // 2], rng.integers(-(1 << 40), 1 << 40, int(rng.integers(0, 300)))]))
        assert np.array_equal(union_keys(a, b), np.union1d(a, b))
        pts = rng.normal(size=(int(rng.integers(0, 400)), 3))
        ref = np.unique(_pack(np.floor(pts / 0.05)))
        got = voxel_keys(pts, 0.05)
        assert got.dtype == ref.dtype and np.array_equal(got, ref)


def test_dilations_equal_scipy():
    rng = np.random.default_rng(5)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(1, 50, 2))
        mask = rng.random((h, w)) < rng.uniform(0.0, 0.3)
        se = disk(float(rng.choice([1.0, 1.8, 2.3, 3.5])))
        assert np.array_equal(dilate(mask, se), ndimage.binary_dilation(mask, structure=se))
        assert np.array_equal(dilate8(mask), ndimage.binary_dilation(mask, structure=_EIGHT))


def test_pocket_maxima_equal_a_maximum_filter():
    """The per-region largest unexplored area beside it, against the size image + maximum filter."""
    rng = np.random.default_rng(6)
    for _ in range(100):
        h, w = (int(v) for v in rng.integers(3, 40, 2))
        explored = rng.random((h, w)) < 0.5
        obstacle = rng.random((h, w)) < 0.1
        nav = NavigableMap(explored, obstacle, (0.0, 0.0), 0.1, 0.0, 0.18)
        pockets = _UnexploredPockets(nav)
        size_image = pockets.sizes[pockets.labels]
        beyond = ndimage.maximum_filter(size_image, size=3, mode="nearest")
        regions, n = ndimage.label(rng.random((h, w)) < 0.3, structure=_EIGHT)
        got = pockets.largest_beside_regions(regions, n)
        for lab in range(1, n + 1):
            assert got[lab] == beyond[regions == lab].max()


def test_snapshot_reuses_unchanged_objects_only(walked):
    """objects() keeps an unchanged object's MapObject, and builds a fresh one (same content as a
    snapshot built from scratch) when the object or its neighbour words change."""
    memory: SpatialMemory = copy.deepcopy(walked.memory)  # the walk is shared by other tests
    first = {o.object_id: o for o in memory.objects()}
    memory.semantic._cached = None  # a new snapshot with nothing changed
    again = {o.object_id: o for o in memory.objects()}
    assert all(again[i] is first[i] for i in first)
    # change one object: it and only it (and neighbours whose words change) are rebuilt
    sem = memory.semantic
    oid = next(iter(sem._objects))
    obj = sem._objects[oid]
    obj.votes["lamp"] = 1e9
    obj.refresh()
    obj.version += 1
    sem._cached = None
    now = {o.object_id: o for o in memory.objects()}
    assert now[oid] is not first[oid] and now[oid].category == "lamp"
    fresh_sem = type(sem)(sem.config)
    fresh_sem._objects = sem._objects  # the same objects, no snapshot history
    for o in fresh_sem.objects():
        assert o.description == now[o.object_id].description
        assert np.array_equal(o.centroid, now[o.object_id].centroid)
        reused = now[o.object_id] is first[o.object_id]
        assert reused == (o.description == first[o.object_id].description and o.object_id != oid)
