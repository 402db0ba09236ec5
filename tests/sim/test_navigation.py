"""Navigable map: geodesics vs straight lines, paths and moves that never cross walls."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from metanav.sim.navigation import NavMap


def _inside_walls(house, points: np.ndarray, pad: float = 0.0) -> np.ndarray:
    """Which floor points lie inside (or within ``pad`` of) a wall box below door height."""
    hit = np.zeros(len(points), dtype=bool)
    for w in house.walls:
        if w.lo[1] > 0.5:  # lintels above doors
            continue
        hit |= (
            (points[:, 0] > w.lo[0] - pad) & (points[:, 0] < w.hi[0] + pad)
            & (points[:, 2] > w.lo[2] - pad) & (points[:, 2] < w.hi[2] + pad)
        )
    return hit


def _densify(path: list[np.ndarray], step: float = 0.01) -> np.ndarray:
    out = []
    for a, b in itertools.pairwise(path):
        n = max(2, int(np.linalg.norm(b - a) / step) + 1)
        out.append(a[None, :] + np.linspace(0, 1, n)[:, None] * (b - a)[None, :])
    return np.concatenate(out) if out else np.asarray(path)


def test_navigable_cells_keep_the_agent_radius_from_walls(small_world):
    nav = small_world.navmap
    pts = nav.navigable_points()
    assert len(pts) > 1000
    assert not _inside_walls(small_world.house, pts, pad=nav.agent_radius - nav.resolution).any()
    assert nav.navigable_area_m2 < small_world.house.area_m2


def test_every_room_is_reachable(small_world):
    nav = small_world.navmap
    pts = nav.navigable_points()
    for room in small_world.house.rooms:
        inside = (pts[:, 0] > room.x0) & (pts[:, 0] < room.x1) & (pts[:, 2] > room.z0) & (pts[:, 2] < room.z1)
        assert inside.any(), room.name


def test_geodesic_at_least_straight_line_and_paths_are_clear(small_world):
    nav, house = small_world.navmap, small_world.house
    pts = nav.navigable_points()
    rng = np.random.default_rng(0)
    for _ in range(12):
        a, b = pts[rng.integers(len(pts))], pts[rng.integers(len(pts))]
        d = nav.geodesic_distance(a, [b])
        straight = float(np.linalg.norm(a - b))
        assert math.isfinite(d) and d >= straight - 1e-9
        path = nav.shortest_path(a, b)
        assert path is not None and np.allclose(path[0], a) and np.allclose(path[-1], b)
        length = nav.path_length(path)
        assert straight - 1e-6 <= length <= d * 1.05 + 0.05  # string-pulled grid path vs FMM field: within a few %
        dense = _densify(path)
        assert not _inside_walls(house, dense).any()
        assert all(nav.is_navigable(p) for p in dense[1:-1])


def test_geodesic_to_several_goals_is_the_nearest(small_world):
    nav = small_world.navmap
    pts = nav.navigable_points()
    a, b, c = pts[10], pts[len(pts) // 2], pts[-10]
    both = nav.geodesic_distance(a, [b, c])
    assert both == pytest.approx(min(nav.geodesic_distance(a, [b]), nav.geodesic_distance(a, [c])), abs=1e-6)


def _across_a_wall(small_world) -> tuple[np.ndarray, np.ndarray]:
    """Two navigable points 0.6 m apart on both sides of a full-height wall, far apart by geodesic."""
    nav, house = small_world.navmap, small_world.house
    for w in house.walls:
        if w.lo[1] > 0.0:
            continue
        size = w.hi - w.lo
        along = 0 if size[0] > size[2] else 2
        normal = 2 - along
        for f in np.linspace(0.2, 0.8, 7):
            c = (w.lo + w.hi) / 2
            c[along] = w.lo[along] + f * size[along]
            c[1] = 0.0
            a, b = c.copy(), c.copy()
            a[normal] -= 0.3 + size[normal] / 2
            b[normal] += 0.3 + size[normal] / 2
            if nav.is_navigable(a) and nav.is_navigable(b) and nav.geodesic_distance(a, [b]) > 2.6:
                return a, b
    raise AssertionError("no wall with navigable space on both sides")


def test_agent_cannot_step_through_a_wall(small_world):
    nav, house = small_world.navmap, small_world.house
    a, b = _across_a_wall(small_world)
    geo = nav.geodesic_distance(a, [b])
    pos, walked = a.copy(), [a.copy()]
    for _ in range(2):
        path = nav.shortest_path(pos, b)
        new, moved, blocked = nav.move_toward(pos, b, 1.0)
        assert not blocked and moved <= 1.0 + 1e-9
        # the walked part of the path stays on this side of every wall
        assert not _inside_walls(house, _densify(path)).any()
        assert nav.is_navigable(new)
        walked.append(new)
        pos = new
    assert np.linalg.norm(pos - b) > 0.3  # 2 m of walking does not get through a 0.15 m wall
    # progress along the geodesic equals the distance walked (within grid error)
    assert nav.geodesic_distance(pos, [b]) == pytest.approx(geo - 2.0, abs=0.2)


def test_move_toward_reaches_close_targets_and_flags_walls(small_world):
    nav, house = small_world.navmap, small_world.house
    pts = nav.navigable_points()
    a = pts[len(pts) // 3]
    b = nav.snap(a + np.array([0.4, 0.0, 0.3]))
    new, moved, blocked = nav.move_toward(a, b, 1.0)
    if nav.geodesic_distance(a, [b]) < 0.99:
        assert np.allclose(new, b) and not blocked
    wall = next(w for w in house.walls if w.lo[1] == 0.0)
    inside = (wall.lo + wall.hi) / 2
    inside[1] = 0.0
    _, _, blocked = nav.move_toward(a, inside, 1.0)
    assert blocked  # a target inside a wall is not navigable: it is snapped and flagged
    new, moved, _ = nav.move_toward(a, b, 0.0)
    assert moved == 0.0 and np.allclose(new, a)
    with pytest.raises(ValueError, match="max_distance"):
        nav.move_toward(a, b, -1.0)


def test_bad_navmap_settings(small_world):
    with pytest.raises(ValueError, match="radius"):
        NavMap(small_world.house, agent_radius_m=-0.1, mesh=small_world.mesh)
    with pytest.raises(ValueError, match="resolution"):
        NavMap(small_world.house, resolution_m=0.0, mesh=small_world.mesh)
    with pytest.raises(ValueError, match="at least one goal"):
        small_world.navmap.geodesic_distance(np.zeros(3), [])


@pytest.mark.parametrize("seed", [0, 7, 11])
def test_every_door_is_passable(seed: int):
    """Furniture never cuts a door (and the rooms behind it) off the navigable component."""
    from metanav.config import load_config
    from metanav.sim.world import world_for_config

    world = world_for_config(seed, load_config("fast"))
    for door in world.house.doors:
        assert world.navmap.is_navigable(door.position), (seed, door)


def test_narrow_band_moves_follow_the_whole_grid_paths(small_world):
    """A move's narrow-band field gives the very path the whole-grid field gives (same cells, same
    floats), near and far, including targets off the map that get snapped."""
    nav = small_world.navmap
    pts = nav.navigable_points()
    rng = np.random.default_rng(7)
    used_band = 0
    for _ in range(12):
        a = pts[rng.integers(len(pts))]
        b = pts[rng.integers(len(pts))] + np.array([rng.uniform(-0.3, 0.3), 0.0, rng.uniform(-0.3, 0.3)])
        if rng.random() < 0.5:  # a near target: the band stays small
            b = a + np.array([rng.uniform(-1.5, 1.5), 0.0, rng.uniform(-1.5, 1.5)])
        nav._fields.clear()
        nav._banded.clear()
        banded = nav.shortest_path(a, b)
        used_band += int(len(nav._banded) == 1 and not nav._fields)  # else the band fell short: whole grid
        nav._banded.clear()
        target = b if nav.is_navigable(b) else nav.snap(b)
        nav.distance_field([np.array([target[0], 0.0, target[2]])])  # whole grid, now cached
        whole = nav.shortest_path(a, b)
        assert (banded is None) == (whole is None)
        if whole is not None:
            assert len(banded) == len(whole) and all(np.array_equal(p, q) for p, q in zip(banded, whole))
    assert used_band >= 5  # the near targets at least were walked on a band


def test_a_length_limited_path_is_a_prefix_of_the_whole_path(small_world):
    nav = small_world.navmap
    pts = nav.navigable_points()
    rng = np.random.default_rng(11)
    cut = 0
    for _ in range(8):
        a, b = pts[rng.integers(len(pts))], pts[rng.integers(len(pts))]
        whole = nav.shortest_path(a, b)
        part = nav.shortest_path(a, b, max_length_m=1.0)
        assert (whole is None) == (part is None)
        if whole is None:
            continue
        assert len(part) <= len(whole) and all(np.array_equal(p, q) for p, q in zip(part, whole))
        assert len(part) == len(whole) or NavMap.path_length(part) >= 1.0  # cut only past 1 m
        cut += int(len(part) < len(whole))
    assert cut >= 1
