"""Frontier regions: free voxels with an unknown neighbour (paper Eq. 2), grouped on the floor.

The voxel kernel counts, per floor cell, the frontier voxels in the walkable band (floor up to
``frontier_band_height_m``). A floor cell is a frontier cell when it has such voxels, is not an
obstacle, touches explored floor and touches unexplored floor — the last two keep only the boundary
of the explored area (a free voxel beside a table's unseen underside is not a place to explore).
Frontier cells are grouped into 8-connected regions (``scipy.ndimage.label``); small ones are
dropped, and so are new ones beyond which only a small enclosed pocket of unexplored floor lies
(behind a sofa, in a corner: less than ``min_unexplored_beyond_m2``; a region already tracked keeps
its id while its pocket shrinks, so a committed frontier does not vanish under the planner),
and each region gets a navigable approach point reachable from the agent (regions with none are
dropped: the agent cannot go there).

Regions are tracked across steps: a new region inherits the id of the old region it overlaps most
(then the nearest old centroid within ``frontier_match_distance_m``); the rest get fresh ids. Each
keeps the camera view that looked at it most squarely, downscaled, for the VLM prompt.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from metanav.mapping.config import MappingConfig
from metanav.mapping.navmap import NavigableMap, dilate
from metanav.types import FrontierRegion, Observation

_EIGHT = np.ones((3, 3), dtype=bool)


def dilate8(mask: np.ndarray) -> np.ndarray:
    """8-neighbour binary dilation (outside the grid empty), by OpenCV's uint8 dilation."""
    return dilate(mask, _EIGHT)


def downscale(rgb: np.ndarray, longest: int) -> np.ndarray:
    """RGB image shrunk by the smallest integer stride that brings its longest side to at most
    ``longest`` (cheap at 1280², and what a VLM prompt needs)."""
    h, w = rgb.shape[:2]
    f = max(1, -(-max(h, w) // max(int(longest), 1)))
    return np.ascontiguousarray(rgb[::f, ::f]) if f > 1 else rgb.copy()


def _nearest_true(mask: np.ndarray, i: int, k: int, radius: float) -> tuple[int, int] | None:
    """The True cell of ``mask`` nearest to (i, k) within ``radius`` cells (a windowed search: one
    region needs a 31×31 window, not a distance transform of the whole map)."""
    r = int(np.ceil(radius))
    i0, k0 = max(i - r, 0), max(k - r, 0)
    found = np.argwhere(mask[i0 : i + r + 1, k0 : k + r + 1])
    if len(found) == 0:
        return None
    d2 = (found[:, 0] + i0 - i) ** 2 + (found[:, 1] + k0 - k) ** 2
    best = int(np.argmin(d2))
    if d2[best] > radius * radius:
        return None
    return int(found[best, 0] + i0), int(found[best, 1] + k0)


def view_score(obs: Observation, point: np.ndarray, t_cam_world: np.ndarray | None = None) -> float:
    """How squarely a view looks at a world point: in (0.01, 1] when the point projects into the
    image (1 at the centre), else at most 0.01 by how well the camera faces it (so every region gets
    the view that at least faces it; real sightings always win)."""
    if t_cam_world is None:
        t_cam_world = np.linalg.inv(obs.camera_pose)
    pc = t_cam_world[:3, :3] @ point + t_cam_world[:3, 3]
    k = obs.intrinsics
    if pc[2] > 0.1:
        du = abs(k.fx * pc[0] / pc[2]) / (k.width / 2.0)  # offset from the principal point
        dv = abs(k.fy * pc[1] / pc[2]) / (k.height / 2.0)
        if du < 1.0 and dv < 1.0:
            return float(0.01 + 0.99 * (1.0 - max(du, dv)))
    forward = obs.camera_pose[:3, 2][[0, 2]]
    to_point = (point - obs.camera_pose[:3, 3])[[0, 2]]
    norm = float(np.linalg.norm(forward) * np.linalg.norm(to_point))
    cos = float(forward @ to_point) / norm if norm > 1e-9 else -1.0
    return 0.005 * (1.0 + cos)


@dataclass
class _Tracked:
    region: FrontierRegion
    cells: np.ndarray  # (N,) int64 keys of global floor cells
    view_score: float = 0.0


@dataclass
class FrontierTracker:
    """Extracts frontier regions each step and keeps their ids and views stable."""

    config: MappingConfig
    next_id: int = 0
    tracked: list[_Tracked] = field(default_factory=list)

    def reset(self) -> None:
        self.next_id = 0
        self.tracked = []

    def regions(self) -> list[FrontierRegion]:
        return [t.region for t in self.tracked]

    # --- extraction ------------------------------------------------------------------------------
    def candidate_cells(self, frontier_count: np.ndarray, navmap: NavigableMap) -> np.ndarray:
        """Boolean floor grid of frontier cells (see the module docstring)."""
        explored, obstacle = navmap.explored, navmap.obstacle
        unexplored = ~explored & ~obstacle
        near_explored = dilate8(explored)
        near_unexplored = dilate8(unexplored)
        return (frontier_count > 0) & ~obstacle & near_explored & near_unexplored

    def update(
        self,
        frontier_count: np.ndarray,
        navmap: NavigableMap,
        cell_offset: tuple[int, int],
        agent_position: np.ndarray,
        observations: list[Observation],
        step: int,
    ) -> list[FrontierRegion]:
        """Re-extract regions from this step's map and match them to last step's."""
        cfg = self.config
        cand = self.candidate_cells(frontier_count, navmap)
        labels, n = ndimage.label(cand, structure=_EIGHT)
        if n == 0:
            self.tracked = []
            return []
        beyond = _UnexploredPockets(navmap).largest_beside_regions(labels, n)
        reach = navmap.reachable_from(agent_position)
        max_approach_cells = max(2.0, 1.5 / navmap.resolution_m)
        new: list[tuple[FrontierRegion, np.ndarray, bool]] = []
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        objects = ndimage.find_objects(labels)
        for lab, sl in enumerate(objects, start=1):
            if sl is None or sizes[lab] < cfg.min_frontier_cells:
                continue
            local = labels[sl] == lab
            cells = np.argwhere(local) + np.array([sl[0].start, sl[1].start])
            if len(cells) < cfg.min_frontier_cells:
                continue
            # only a small enclosed pocket (behind a sofa, a corner) lies beyond it: not a new
            # frontier; one already tracked keeps its id while it shrinks (no churn for the planner)
            pocketed = float(beyond[lab]) < cfg.min_unexplored_beyond_m2 / navmap.resolution_m**2
            world = navmap.cells_to_world(cells)
            centroid = world.mean(axis=0)
            # approach: the reachable navigable cell nearest to the region cell nearest the centroid
            anchor = cells[int(np.argmin(((world - centroid) ** 2).sum(axis=1)))]
            approach = _nearest_true(reach, int(anchor[0]), int(anchor[1]), max_approach_cells)
            if approach is None:
                continue  # nothing reachable within 1.5 m: the agent cannot go there
            ai, ak = approach
            r = navmap.resolution_m
            lo = np.array([world[:, 0].min() - r / 2, navmap.floor_y, world[:, 2].min() - r / 2])
            hi = np.array([world[:, 0].max() + r / 2, navmap.floor_y + cfg.frontier_band_height_m, world[:, 2].max() + r / 2])
            region = FrontierRegion(
                region_id=-1,
                centroid=centroid,
                extent_min=lo,
                extent_max=hi,
                num_voxels=int(frontier_count[cells[:, 0], cells[:, 1]].sum()),
                approach_point=navmap.cell_to_world(int(ai), int(ak)),
                first_seen_step=step,
                last_seen_step=step,
            )
            keys = frontier_cell_keys(cells, cell_offset)
            new.append((region, keys, pocketed))
        self._match(new, observations, step)
        return self.regions()

    # --- tracking --------------------------------------------------------------------------------
    def _match(
        self, new: list[tuple[FrontierRegion, np.ndarray, bool]], observations: list[Observation], step: int
    ) -> None:
        """Give each new region the id of the old one it overlaps most, else of the nearest old
        centroid within ``frontier_match_distance_m``, else a fresh id. Pocketed regions survive
        only through an overlap with a tracked one."""
        old = self.tracked
        pairs = []
        if old and new:
            all_keys = np.concatenate([t.cells for t in old])
            all_lab = np.concatenate([np.full(len(t.cells), b) for b, t in enumerate(old)])
            order = np.argsort(all_keys, kind="stable")
            sorted_keys, sorted_lab = all_keys[order], all_lab[order]
            for a, (_, keys, _) in enumerate(new):
                pos = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
                hit = sorted_keys[pos] == keys
                counts = np.bincount(sorted_lab[pos[hit]], minlength=len(old))
                pairs.extend((int(counts[b]), a, b) for b in np.nonzero(counts)[0])
        assigned: dict[int, int] = {}
        used_old: set[int] = set()
        for _, a, b in sorted(pairs, reverse=True):
            if a not in assigned and b not in used_old:
                assigned[a] = b
                used_old.add(b)
        limit = self.config.frontier_match_distance_m
        for a, (region, _, pocketed) in enumerate(new):
            if a in assigned or pocketed:
                continue
            best, best_d = None, limit
            for b, t in enumerate(old):
                if b in used_old:
                    continue
                d = float(np.linalg.norm((region.centroid - t.region.centroid)[[0, 2]]))
                if d < best_d:
                    best, best_d = b, d
            if best is not None:
                assigned[a] = best
                used_old.add(best)
        tracked: list[_Tracked] = []
        scaled: dict[int, np.ndarray] = {}
        inverses = [np.linalg.inv(o.camera_pose) for o in observations]
        for a, (region, keys, pocketed) in enumerate(new):
            if pocketed and a not in assigned:
                continue
            item = _Tracked(region, keys)
            if a in assigned:
                prev = old[assigned[a]]
                region.region_id = prev.region.region_id
                region.first_seen_step = prev.region.first_seen_step
                region.view = prev.region.view
                item.view_score = prev.view_score
            else:
                region.region_id = self.next_id
                self.next_id += 1
            self._pick_view(item, observations, inverses, scaled)
            tracked.append(item)
        self.tracked = tracked

    def _pick_view(
        self, item: _Tracked, observations: list[Observation], inverses: list[np.ndarray], scaled: dict[int, np.ndarray]
    ) -> None:
        """Keep the view that looks at the region most squarely; fresh views win unless much worse."""
        target = item.region.centroid + np.array([0.0, 0.5, 0.0])
        best, best_score = None, 0.0
        for n, obs in enumerate(observations):
            s = view_score(obs, target, inverses[n])
            if s > best_score:
                best, best_score = n, s
        if best is None or best_score < 0.5 * item.view_score:
            return
        if best not in scaled:
            scaled[best] = downscale(observations[best].rgb, self.config.best_view_size)
        item.region.view = scaled[best]
        item.view_score = best_score


class _UnexploredPockets:
    """The 8-connected unexplored areas of the floor grid and their sizes (cells); areas touching
    the grid border are unbounded (inf), since the unknown continues beyond it. Asked only at the
    cells of frontier regions (no size image or maximum filter over the whole grid)."""

    _OFFSETS = np.array([(di, dk) for di in (-1, 0, 1) for dk in (-1, 0, 1)])

    def __init__(self, navmap: NavigableMap) -> None:
        unexplored = ~navmap.explored & ~navmap.obstacle
        self.labels, n = ndimage.label(unexplored, structure=_EIGHT)
        sizes = np.bincount(self.labels.ravel(), minlength=n + 1).astype(np.float64)
        labels = self.labels
        border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
        sizes[border] = np.inf
        sizes[0] = 0.0
        self.sizes = sizes

    def largest_beside_regions(self, regions: np.ndarray, n: int) -> np.ndarray:
        """(n + 1,) per label of ``regions`` (a label image, 0 = none): the largest unexplored area
        in the 3×3 neighbourhoods of its cells (clipped at the grid border, as a maximum filter in
        "nearest" mode sees it), all regions in one pass over their cells."""
        ci, ck = np.nonzero(regions)
        h, w = self.labels.shape
        ii = np.clip(ci[:, None] + self._OFFSETS[None, :, 0], 0, h - 1)
        kk = np.clip(ck[:, None] + self._OFFSETS[None, :, 1], 0, w - 1)
        out = np.zeros(n + 1)
        np.maximum.at(out, regions[ci, ck], self.sizes[self.labels[ii, kk]].max(axis=1))
        return out


def frontier_cell_keys(cells: np.ndarray, offset: tuple[int, int]) -> np.ndarray:
    """Integer keys of global floor cells (stable under grid growth)."""
    stride = np.int64(1 << 31)
    return (cells[:, 0] + offset[0]).astype(np.int64) * stride + (cells[:, 1] + offset[1])


