"""Pass 4 of a house, passability: where furniture would split a room and cut a door off, the floor
object whose removal reconnects it is taken out, so every door (hence every room) stays reachable.
"""

from __future__ import annotations

import numpy as np

from metanav.sim.config import SimConfig
from metanav.sim.house.model import Box, Door, ObjectInstance, Room
from metanav.sim.vocabulary import Vocabulary

_PASS_RES = 0.05  # raster cell, metres
_PASS_HEIGHT = 1.5  # objects lower than this block the way (the default agent height)


def _door_components(cfg: SimConfig, rooms: list[Room], doors: list[Door], walls: list[Box],
                     objects: list[ObjectInstance], vocab: Vocabulary) -> np.ndarray:
    """Label of the navigable component at each door's centre (0 = the door is not navigable), from a
    2D raster of wall and object footprints eroded by ``sim.passage_radius_m``."""
    lo = np.array([min(r.x0 for r in rooms), min(r.z0 for r in rooms)]) - 0.2
    hi = np.array([max(r.x1 for r in rooms), max(r.z1 for r in rooms)]) + 0.2
    shape = (int(np.ceil((hi[1] - lo[1]) / _PASS_RES)), int(np.ceil((hi[0] - lo[0]) / _PASS_RES)))

    eps = 1e-6  # coordinates lie on the 5 cm grid up to float error: touching rooms must not leave a gap

    def cells(x0: float, z0: float, x1: float, z1: float, inner: bool) -> tuple[slice, slice]:
        if inner:
            f0, f1 = (lambda v: np.ceil(v - eps)), (lambda v: np.floor(v + eps))
        else:
            f0, f1 = (lambda v: np.floor(v + eps)), (lambda v: np.ceil(v - eps))
        c0, c1 = int(f0((x0 - lo[0]) / _PASS_RES)), int(f1((x1 - lo[0]) / _PASS_RES))
        r0, r1 = int(f0((z0 - lo[1]) / _PASS_RES)), int(f1((z1 - lo[1]) / _PASS_RES))
        return slice(max(r0, 0), max(r1, 0)), slice(max(c0, 0), max(c1, 0))

    free = np.zeros(shape, dtype=bool)
    for r in rooms:
        free[cells(r.x0, r.z0, r.x1, r.z1, True)] = True
    boxes = [w for w in walls if w.lo[1] < _PASS_HEIGHT]
    boxes += [o.aabb for o in objects if o.aabb.lo[1] < _PASS_HEIGHT and not vocab.category(o.category).walkable]
    for b in boxes:
        free[cells(b.lo[0], b.lo[2], b.hi[0], b.hi[2], False)] = False
    from scipy import ndimage  # local: only generation needs it

    navigable = (ndimage.distance_transform_edt(free) - 0.5) * _PASS_RES > cfg.passage_radius_m
    labels, _ = ndimage.label(navigable)
    out = np.zeros(len(doors), dtype=np.int64)
    for i, d in enumerate(doors):
        p = d.position
        r, c = int((p[2] - lo[1]) / _PASS_RES), int((p[0] - lo[0]) / _PASS_RES)
        window = labels[max(r - 1, 0): r + 2, max(c - 1, 0): c + 2]
        found = window[window > 0]
        out[i] = int(np.bincount(found).argmax()) if found.size else 0
    return out


def _disconnected(labels: np.ndarray) -> int:
    if not (labels > 0).any():
        return len(labels)
    main = np.bincount(labels[labels > 0]).argmax()
    return int(np.sum(labels != main))


def _without(objects: list[ObjectInstance], removed: int) -> list[ObjectInstance]:
    """Drop an instance and everything standing on or belonging to it."""
    gone = {removed}
    changed = True
    while changed:
        changed = False
        for o in objects:
            if o.parent in gone and o.instance_id not in gone:
                gone.add(o.instance_id)
                changed = True
    return [o for o in objects if o.instance_id not in gone]


def ensure_passable(cfg: SimConfig, vocab: Vocabulary, rooms: list[Room], doors: list[Door], walls: list[Box],
                     objects: list[ObjectInstance]) -> list[ObjectInstance]:
    """Furniture may split a room so that one of its doors (and the rooms behind it) is cut off: remove,
    one at a time, the floor object whose removal reconnects most doors, until every door is reachable."""
    labels = _door_components(cfg, rooms, doors, walls, objects, vocab)
    for _ in range(40):
        bad = _disconnected(labels)
        if bad == 0:
            break
        main = np.bincount(labels[labels > 0]).argmax() if (labels > 0).any() else -1
        suspects = {rid for d, lab in zip(doors, labels) if lab != main for rid in d.rooms}
        candidates = [o for o in objects if o.room_id in suspects and o.placement in ("wall", "free")
                      and not vocab.category(o.category).walkable]
        if not candidates:
            break
        best = None
        # smallest first: take out a chair or a plant rather than the bed, if that is enough
        for o in sorted(candidates, key=lambda o: (float(o.dims[0] * o.dims[2]), o.instance_id)):
            trial = _without(objects, o.instance_id)
            trial_labels = _door_components(cfg, rooms, doors, walls, trial, vocab)
            score = _disconnected(trial_labels)
            if best is None or score < best[0]:
                best = (score, trial, trial_labels)
            if score == 0:
                break
        assert best is not None
        objects, labels = best[1], best[2]
    return objects
