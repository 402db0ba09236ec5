"""Three-state TSDF voxel map: every voxel is exactly one of free, occupied or unknown.

Fusion is the classic projective TSDF of Curless & Levoy (the paper's Eq. 1 setting): each voxel
centre is moved into the camera frame, projected to a pixel, and the signed distance
``sdf = depth(pixel) − z(voxel)`` is folded into a cumulative weighted average. Unlike 3D-Mem's grid,
the three states come from the TSDF sign *and* its weight:

* **unknown**  — weight below ``min_weight``: no valid ray ever reached the voxel;
* **free**     — observed and TSDF > 0: the voxel lies between a camera and a measured surface (free
  space is carved along every valid ray, also beyond the truncation band, up to the surface);
* **occupied** — observed and TSDF ≤ 0: at most ``behind_surface_m`` behind a measured surface.

Voxels farther behind a surface are occluded and stay unknown. Invalid depth (0, NaN, inf, nearer
than ``min_depth_m`` or beyond ``max_depth_m``) updates nothing along its ray. Weights only grow, so a
voxel once known never returns to unknown, which makes |V_unk| monotone non-increasing.

Speed: instead of projecting every voxel of the grid each frame (3D-Mem, :func:`fuse_naive`, kept as
the reference the benchmark and tests compare against), :meth:`VoxelMap.integrate` visits only the
voxels inside the axis-aligned box around the camera and the frame's valid back-projected points,
in a compiled numba kernel. The kernels are serial on purpose: on the two shared cores a parallel
kernel stalls at its barriers whenever another process holds a core (measured: 3 ms serial vs 20–50
ms parallel under load), and serial is already well inside the budget. The grid is a dense array with a global-index offset that
re-allocates (with slack) when a view leaves it, so the house extent never has to be known.
"""

from __future__ import annotations

import math
import os
import warnings

import numpy as np
from numba import njit as _numba_njit

from metanav.mapping.config import MappingConfig
from metanav.types import CameraIntrinsics

FREE = 0
OCCUPIED = 1
UNKNOWN = -1

# numba's TBB layer is too old on some machines; numba falls back to another layer on its own.
warnings.filterwarnings("ignore", message=".*TBB threading layer.*")


def _cache_is_writable() -> bool:
    """numba caches compiled kernels next to this file or in the user's cache dir; where neither
    is writable (a read-only install, no home) it would raise, so compile in memory instead."""
    candidates = [os.environ.get("NUMBA_CACHE_DIR"), os.path.dirname(os.path.abspath(__file__)),
                  os.path.expanduser("~/.cache")]
    return any(c and os.path.isdir(c) and os.access(c, os.W_OK) for c in candidates)


_CACHE = _cache_is_writable()


def njit(*args: object, **kwargs: object):
    """``numba.njit`` with ``cache`` only where a cache directory is writable."""
    kwargs["cache"] = kwargs.get("cache", True) and _CACHE
    return _numba_njit(*args, **kwargs)


# --------------------------------------------------------------------------------------------------
# numba kernels
# --------------------------------------------------------------------------------------------------


@njit(cache=True)
def _depth_bounds(depth, stride, fx, fy, cx, cy, rot, trans, dmin, dmax):  # pragma: no cover - numba
    """World AABB of the valid back-projected pixels on a ``stride`` grid. Returns (lo, hi, n)."""
    h, w = depth.shape
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    n = 0
    for v in range(0, h, stride):
        yn = (v - cy) / fy
        for u in range(0, w, stride):
            d = depth[v, u]
            if not (d >= dmin and d <= dmax):  # also rejects NaN
                continue
            xc = (u - cx) / fx * d
            yc = yn * d
            n += 1
            for a in range(3):
                p = rot[a, 0] * xc + rot[a, 1] * yc + rot[a, 2] * d + trans[a]
                lo[a] = min(lo[a], p)
                hi[a] = max(hi[a], p)
    return lo, hi, n


@njit(cache=True)
def _fuse_box(
    tsdf, weight, depth, fx, fy, cx, cy, rot_cw, trans_cw, origin, voxel, box, trunc, behind,
    dmin, dmax, max_w, min_w, region,
):  # pragma: no cover - numba
    """Fuse one depth frame into the voxels of ``box`` = (i0, i1, j0, j1, k0, k1) (array indices).

    ``rot_cw``/``trans_cw`` map world points into the camera frame, ``origin`` is the world centre of
    voxel (0, 0, 0). Returns how many voxels inside ``region`` (array-index box) became known.
    """
    h, w = depth.shape
    i0, i1, j0, j1, k0, k1 = box[0], box[1], box[2], box[3], box[4], box[5]
    newly = np.zeros(i1 - i0, dtype=np.int64)
    for ii in range(i1 - i0):
        i = i0 + ii
        px = origin[0] + i * voxel
        in_rx = region[0] <= i < region[1]
        for j in range(j0, j1):
            py = origin[1] + j * voxel
            in_rxy = in_rx and region[2] <= j < region[3]
            # camera coordinates of voxel (i, j, k0); each k step adds the z column of rot_cw·voxel
            bx = rot_cw[0, 0] * px + rot_cw[0, 1] * py + trans_cw[0]
            by = rot_cw[1, 0] * px + rot_cw[1, 1] * py + trans_cw[1]
            bz = rot_cw[2, 0] * px + rot_cw[2, 1] * py + trans_cw[2]
            for k in range(k0, k1):
                pz = origin[2] + k * voxel
                zc = bz + rot_cw[2, 2] * pz
                if zc < dmin:
                    continue
                xc = bx + rot_cw[0, 2] * pz
                yc = by + rot_cw[1, 2] * pz
                u = math.floor(fx * xc / zc + cx + 0.5)
                v = math.floor(fy * yc / zc + cy + 0.5)
                if u < 0 or u >= w or v < 0 or v >= h:
                    continue
                d = depth[v, u]
                if not (d >= dmin and d <= dmax):
                    continue
                sdf = d - zc
                if sdf < -behind:
                    continue
                val = sdf / trunc
                val = min(val, 1.0)
                w_old = weight[i, j, k]
                w_new = w_old + 1.0
                tsdf[i, j, k] = (tsdf[i, j, k] * w_old + val) / w_new
                weight[i, j, k] = min(max_w, w_new)
                if w_old < min_w and w_new >= min_w and in_rxy and region[4] <= k < region[5]:
                    newly[ii] += 1
    return newly.sum()


@njit(cache=True)
def _column_maps_box(
    tsdf, weight, min_w, floor_j, obs_j0, obs_j1, band_j1, i0, i1, k0, k1, explored, obstacle, frontier
):  # pragma: no cover - numba
    """Per floor cell (i, k) of the box [i0, i1) × [k0, k1): explored, obstacle and the number of
    frontier voxels in the band, written into the three output grids.

    ``floor_j`` is the array layer just above the floor (layer 0); the layer below is the floor
    itself. Explored = the floor voxel was seen occupied, or the floor-level voxel was seen free
    and the floor voxel not (free there too means air over a drop: another storey, a stairwell).
    Obstacle = an occupied voxel in layers [obs_j0, obs_j1). Frontier voxels (paper Eq. 2): free
    voxels in layers [floor_j, band_j1) with an unknown 6-neighbour (the band's top is not looked
    past, so the unexplored space under the ceiling does not make every wall a frontier). Loops run
    with k innermost, the arrays' contiguous axis.
    """
    nx, ny, nz = tsdf.shape
    for i in range(i0, i1):
        for k in range(k0, k1):
            explored[i, k] = False
            obstacle[i, k] = False
            frontier[i, k] = 0
        fj = floor_j - 1
        has_below = 0 <= fj < ny
        if 0 <= floor_j < ny:
            for k in range(k0, k1):
                # free just above the floor, unless the floor voxel itself was seen free: then
                # this is air over a drop (a lower storey, a stairwell), not floor
                air_below = has_below and weight[i, fj, k] >= min_w and tsdf[i, fj, k] > 0.0
                if weight[i, floor_j, k] >= min_w and tsdf[i, floor_j, k] > 0.0 and not air_below:
                    explored[i, k] = True
        if has_below:
            for k in range(k0, k1):
                if weight[i, fj, k] >= min_w and tsdf[i, fj, k] <= 0.0:
                    explored[i, k] = True
        for j in range(max(obs_j0, 0), min(obs_j1, ny)):
            for k in range(k0, k1):
                if weight[i, j, k] >= min_w and tsdf[i, j, k] <= 0.0:
                    obstacle[i, k] = True
        for j in range(max(floor_j, 0), min(band_j1, ny)):
            for k in range(k0, k1):
                if weight[i, j, k] < min_w or tsdf[i, j, k] <= 0.0:
                    continue
                if (
                    i == 0 or weight[i - 1, j, k] < min_w
                    or i == nx - 1 or weight[i + 1, j, k] < min_w
                    or k == 0 or weight[i, j, k - 1] < min_w
                    or k == nz - 1 or weight[i, j, k + 1] < min_w
                    or j == 0 or weight[i, j - 1, k] < min_w
                    or (j + 1 < band_j1 and (j + 1 >= ny or weight[i, j + 1, k] < min_w))
                ):
                    frontier[i, k] += 1


# --------------------------------------------------------------------------------------------------
# The map
# --------------------------------------------------------------------------------------------------


def _valid_depth(depth: np.ndarray, dmin: float, dmax: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.isfinite(depth) & (depth >= dmin) & (depth <= dmax)


def check_config(config: MappingConfig) -> None:
    """Raise ``ValueError`` naming a mapping setting the grid cannot be built with (the harness checks
    this before a run writes anything; the grid itself is built at an episode's first step)."""
    for name in ("voxel_size_m", "truncation_m", "max_depth_m"):
        if not float(getattr(config, name)) > 0:
            raise ValueError(f"mapping.{name} must be positive, got {getattr(config, name)}")
    if config.min_depth_m >= config.max_depth_m:
        raise ValueError(f"mapping.min_depth_m must be below mapping.max_depth_m, got {config.min_depth_m} >= {config.max_depth_m}")


class VoxelMap:
    """Dense, growing three-state TSDF grid anchored at the floor under the first pose.

    Global voxel index ``g`` covers world ``[anchor + g·s, anchor + (g+1)·s)``; the arrays hold
    ``g ∈ [offset, offset + shape)``. The anchor's y is the floor, so layer 0 is the first voxel
    above the floor and layer −1 contains the floor surface.
    """

    def __init__(self, config: MappingConfig, anchor: np.ndarray) -> None:
        check_config(config)
        self.config = config
        self.voxel = float(config.voxel_size_m)
        self.anchor = np.asarray(anchor, dtype=np.float64).reshape(3).copy()
        s = self.voxel
        half = math.ceil(config.initial_half_extent_m / s)
        lo = np.array([-half, math.floor(config.initial_height_min_m / s), -half])
        hi = np.array([half, math.ceil(config.initial_height_max_m / s), half])
        self.offset = lo.astype(np.int64)
        shape = tuple(int(v) for v in hi - lo)
        self.tsdf = np.zeros(shape, dtype=np.float32)
        self.weight = np.zeros(shape, dtype=np.float32)
        r = math.ceil(config.unknown_region_half_extent_m / s)
        below = round(config.unknown_region_below_m / s)
        self.region_lo = np.array([-r, -below, -r], dtype=np.int64)
        self.region_hi = np.array([r, max(1, round(config.unknown_region_height_m / s)), r], dtype=np.int64)
        self.known_in_region = 0
        # 2D column maps (explored, obstacle, frontier count), refreshed only where frames changed
        self._columns: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._column_params: tuple[float, float, float] | None = None
        self._dirty: list[tuple[int, int, int, int]] = []

    # --- indices ---------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int, int]:
        return self.tsdf.shape  # type: ignore[return-value]

    @property
    def origin_center(self) -> np.ndarray:
        """World centre of array voxel (0, 0, 0)."""
        return self.anchor + (self.offset + 0.5) * self.voxel

    def world_to_global(self, points: np.ndarray) -> np.ndarray:
        return np.floor((np.asarray(points, dtype=np.float64) - self.anchor) / self.voxel).astype(np.int64)

    def array_to_world(self, idx: np.ndarray) -> np.ndarray:
        """World centres of array indices (N, 3)."""
        return self.anchor + (np.asarray(idx, dtype=np.float64) + self.offset + 0.5) * self.voxel

    def layer(self, height_m: float) -> int:
        """Array y index of the voxel layer containing ``height_m`` above the floor."""
        return math.floor(height_m / self.voxel) - int(self.offset[1])

    # --- growth ----------------------------------------------------------------------------------
    def ensure_contains(self, lo_world: np.ndarray, hi_world: np.ndarray) -> bool:
        """Grow the arrays (with ``grow_margin_m`` slack) so the world box fits. True if it grew."""
        g_lo = self.world_to_global(lo_world)
        g_hi = self.world_to_global(hi_world) + 1
        cur_lo = self.offset
        cur_hi = self.offset + np.array(self.shape)
        if np.all(g_lo >= cur_lo) and np.all(g_hi <= cur_hi):
            return False
        margin = math.ceil(self.config.grow_margin_m / self.voxel)
        new_lo = np.where(g_lo < cur_lo, g_lo - margin, cur_lo)
        new_hi = np.where(g_hi > cur_hi, g_hi + margin, cur_hi)
        shape = tuple(int(v) for v in new_hi - new_lo)
        if int(np.prod(shape)) > 400_000_000:
            raise ValueError(f"voxel grid would grow to {shape} voxels: camera poses look wrong")
        tsdf = np.zeros(shape, dtype=np.float32)
        weight = np.zeros(shape, dtype=np.float32)
        a = cur_lo - new_lo
        b = a + np.array(self.shape)
        tsdf[a[0]:b[0], a[1]:b[1], a[2]:b[2]] = self.tsdf
        weight[a[0]:b[0], a[1]:b[1], a[2]:b[2]] = self.weight
        self.tsdf, self.weight, self.offset = tsdf, weight, new_lo.astype(np.int64)
        self._columns = None  # re-derived in full at the next column_maps()
        self._dirty = []
        return True

    def _region_array_box(self) -> np.ndarray:
        lo = self.region_lo - self.offset
        hi = self.region_hi - self.offset
        return np.array([lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]], dtype=np.int64)

    # --- fusion ----------------------------------------------------------------------------------
    def frame_bounds(
        self, depth: np.ndarray, intrinsics: CameraIntrinsics, t_world_cam: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """World AABB of the camera centre and the valid back-projected pixels (the back-projection
        stage); the fusion only has to visit voxels in it (plus the behind-surface band).

        Pixels are sampled on a grid of ~65k (every pixel up to 256²; every 5th at 1280²) and the
        box is padded by the lateral gap between samples at the maximum range."""
        cfg = self.config
        rot = np.ascontiguousarray(t_world_cam[:3, :3], dtype=np.float64)
        trans = np.ascontiguousarray(t_world_cam[:3, 3], dtype=np.float64)
        h, w = depth.shape
        stride = max(1, math.ceil(math.sqrt(h * w / 65536.0)))
        lo, hi, n = _depth_bounds(
            depth, stride, intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy, rot, trans,
            float(cfg.min_depth_m), float(cfg.max_depth_m),
        )
        if n == 0:
            return trans.copy(), trans.copy(), 0
        gap = 0.0 if stride == 1 else stride * cfg.max_depth_m / min(intrinsics.fx, intrinsics.fy)
        pad = cfg.behind_surface_m + self.voxel + gap
        lo = np.minimum(lo, trans) - pad
        hi = np.maximum(hi, trans) + pad
        return lo, hi, int(n)

    def integrate(
        self,
        depth: np.ndarray,
        intrinsics: CameraIntrinsics,
        t_world_cam: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray, int] | None = None,
    ) -> int:
        """Fuse one depth image (z-depth, metres). Returns the number of voxels of the unknown-volume
        region that became known. ``bounds`` is :meth:`frame_bounds`' result when already computed."""
        depth = np.ascontiguousarray(depth, dtype=np.float32)
        if bounds is None:
            bounds = self.frame_bounds(depth, intrinsics, t_world_cam)
        lo, hi, n = bounds
        if n == 0:
            return 0
        self.ensure_contains(lo, hi)
        a = np.maximum(self.world_to_global(lo) - self.offset, 0)
        b = np.minimum(self.world_to_global(hi) + 1 - self.offset, np.array(self.shape))
        box = np.array([a[0], b[0], a[1], b[1], a[2], b[2]], dtype=np.int64)
        self._dirty.append((int(a[0]), int(b[0]), int(a[2]), int(b[2])))
        t_cam_world = np.linalg.inv(t_world_cam)
        cfg = self.config
        newly = _fuse_box(
            self.tsdf, self.weight, depth, intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy,
            np.ascontiguousarray(t_cam_world[:3, :3]), np.ascontiguousarray(t_cam_world[:3, 3]),
            self.origin_center, self.voxel, box, float(cfg.truncation_m), float(cfg.behind_surface_m),
            float(cfg.min_depth_m), float(cfg.max_depth_m), float(cfg.max_weight), float(cfg.min_weight),
            self._region_array_box(),
        )
        self.known_in_region += int(newly)
        return int(newly)

    # --- states ----------------------------------------------------------------------------------
    def known_mask(self) -> np.ndarray:
        return self.weight >= self.config.min_weight

    def state(self) -> np.ndarray:
        """int8 array of the grid: −1 unknown, 0 free, 1 occupied (mutually exclusive, exhaustive)."""
        out = np.full(self.shape, UNKNOWN, dtype=np.int8)
        known = self.known_mask()
        out[known & (self.tsdf > 0)] = FREE
        out[known & (self.tsdf <= 0)] = OCCUPIED
        return out

    def voxel_centers(self, which: int) -> np.ndarray:
        """(N, 3) world centres of the FREE / OCCUPIED / UNKNOWN voxels of the allocated grid."""
        return self.array_to_world(np.argwhere(self.state() == which))

    def region_voxels(self) -> int:
        return int(np.prod(self.region_hi - self.region_lo))

    def unknown_volume_m3(self) -> float:
        """|V_unk| over the fixed region, in m³ (voxels outside the allocated grid count as unknown)."""
        return float(self.region_voxels() - self.known_in_region) * self.voxel**3

    def column_maps(
        self, obstacle_min_m: float, agent_height_m: float, band_height_m: float, floor_m: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(explored, obstacle, frontier-count) floor grids (nx, nz) over the allocated x–z extent,
        for the floor ``floor_m`` above the anchor floor (another storey: the agent's current one).

        Kept between calls: only the columns of the boxes fused since the last call (plus one
        voxel, for the frontier test's neighbours) are recomputed. Returns copies."""
        v = self.voxel
        floor_layer = round(floor_m / v)
        params = (float(obstacle_min_m), float(agent_height_m), float(band_height_m), floor_layer)
        nx, _, nz = self.shape
        if self._columns is None or self._column_params != params:
            self._columns = (
                np.zeros((nx, nz), dtype=np.bool_), np.zeros((nx, nz), dtype=np.bool_), np.zeros((nx, nz), dtype=np.int32)
            )
            self._column_params = params
            boxes = [(0, nx, 0, nz)]
        else:
            boxes = [(max(i0 - 1, 0), min(i1 + 1, nx), max(k0 - 1, 0), min(k1 + 1, nz)) for i0, i1, k0, k1 in self._dirty]
        self._dirty = []
        floor_j = floor_layer - int(self.offset[1])
        obs_j0 = floor_j + math.floor((obstacle_min_m + 1e-6) / v)
        obs_j1 = floor_j + math.floor((agent_height_m - 1e-6) / v) + 1
        band_j1 = floor_j + math.floor((band_height_m - 1e-6) / v) + 1
        explored, obstacle, frontier = self._columns
        for i0, i1, k0, k1 in boxes:
            _column_maps_box(
                self.tsdf, self.weight, float(self.config.min_weight), floor_j, obs_j0, obs_j1, band_j1,
                i0, i1, k0, k1, explored, obstacle, frontier,
            )
        return explored.copy(), obstacle.copy(), frontier.copy()

    @property
    def nbytes(self) -> int:
        return int(self.tsdf.nbytes + self.weight.nbytes)


# --------------------------------------------------------------------------------------------------
# The naive reference (3D-Mem / tsdf-fusion-python style): every voxel of the grid, every frame
# --------------------------------------------------------------------------------------------------


def fuse_naive(vmap: VoxelMap, depth: np.ndarray, intrinsics: CameraIntrinsics, t_world_cam: np.ndarray) -> int:
    """Same update as :meth:`VoxelMap.integrate`, done by projecting *all* voxel centres of the grid
    with numpy, as 3D-Mem does. Kept as the correctness and speed reference; the grid must already
    contain the frame (no growth here, like 3D-Mem's fixed volume)."""
    cfg = vmap.config
    depth = np.asarray(depth, dtype=np.float32)
    h, w = depth.shape
    nx, ny, nz = vmap.shape
    ii, jj, kk = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    centers = vmap.origin_center + np.stack([ii, jj, kk], axis=-1).reshape(-1, 3) * vmap.voxel
    t_cam_world = np.linalg.inv(t_world_cam)
    cam = centers @ t_cam_world[:3, :3].T + t_cam_world[:3, 3]
    zc = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.floor(intrinsics.fx * cam[:, 0] / zc + intrinsics.cx + 0.5)
        v = np.floor(intrinsics.fy * cam[:, 1] / zc + intrinsics.cy + 0.5)
    inside = (zc >= cfg.min_depth_m) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    idx = np.nonzero(inside)[0]
    d = depth[v[idx].astype(np.int64), u[idx].astype(np.int64)]
    ok = _valid_depth(d, cfg.min_depth_m, cfg.max_depth_m)
    sdf = d - zc[idx]
    ok &= sdf >= -cfg.behind_surface_m
    idx, sdf = idx[ok], sdf[ok]
    val = np.minimum(sdf / cfg.truncation_m, 1.0).astype(np.float32)
    flat_t = vmap.tsdf.reshape(-1)
    flat_w = vmap.weight.reshape(-1)
    w_old = flat_w[idx]
    w_new = w_old + 1.0
    flat_t[idx] = (flat_t[idx] * w_old + val) / w_new
    flat_w[idx] = np.minimum(w_new, cfg.max_weight)
    became = (w_old < cfg.min_weight) & (w_new >= cfg.min_weight)
    g = np.stack([ii.reshape(-1)[idx], jj.reshape(-1)[idx], kk.reshape(-1)[idx]], axis=1) + vmap.offset
    in_region = np.all((g >= vmap.region_lo) & (g < vmap.region_hi), axis=1)
    newly = int(np.count_nonzero(became & in_region))
    vmap.known_in_region += newly
    vmap._columns = None  # the whole grid may have changed
    return newly
