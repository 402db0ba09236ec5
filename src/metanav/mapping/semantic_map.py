"""The object-centric semantic map M_sem (paper §3.2): detections → 3D proposals → fused objects.

A detection's mask pixels with valid depth are back-projected (the mask's box is strided so at
most about ``max_points_per_detection`` pixels are read); the depth values are split at gaps
> 0.3 m and only the largest depth segment is kept, so a mask bleeding onto the wall behind an
object does not smear it. The
points are voxel-downsampled (``object_voxel_m``) and described by a 72-bin HSV colour histogram of
the masked pixels.

Association (proximity AND appearance): a proposal is compared with every object whose centroid is
within ``association_distance_m`` plus both half sizes. Spatial agreement is the larger of (a) the
fraction of proposal points with an object point in their 3×3×3 voxel neighbourhood (sorted packed
voxel keys + binary search, no tree to rebuild after each merge) and (b) the
3D IoU of the bounding boxes; visual agreement is histogram intersection. The score
``w·spatial + (1−w)·visual`` (minus 0.15 when the categories differ) must reach
``association_threshold`` and the colours must agree at least ``min_visual_similarity``; the best
object wins, else the proposal becomes a new object. Merging unions the point sets (capped),
re-derives the robust bounding box (1st–99th percentiles), adds confidence-weighted category votes,
averages the histograms, counts the detection and keeps the best view crop.

Pruning: an object detected at most ``prune_max_detections`` times whose place was later in clear,
unoccluded view ``prune_min_misses`` times without being detected again is removed (a spurious
one-off detection).
"""

from __future__ import annotations

import colorsys
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from metanav.mapping.config import MappingConfig
from metanav.mapping.frontiers import downscale
from metanav.mapping.tsdf import njit
from metanav.types import Detection, MapObject, Observation

HIST_BINS = (8, 3, 3)  # hue × saturation × value
CATEGORY_MISMATCH_PENALTY = 0.15
DEPTH_GAP_M = 0.3


# --------------------------------------------------------------------------------------------------
# Proposals
# --------------------------------------------------------------------------------------------------


def color_histogram(pixels: np.ndarray) -> np.ndarray:
    """Normalised HSV histogram (8 hue × 3 saturation × 3 value bins) of (N, 3) uint8 RGB pixels:
    cheap, and robust to the viewpoint changes between views of one object."""
    if len(pixels) == 0:
        return np.full(int(np.prod(HIST_BINS)), 1.0 / np.prod(HIST_BINS))
    rgb = pixels.astype(np.float64) / 255.0
    mx = rgb.max(axis=1)
    mn = rgb.min(axis=1)
    delta = mx - mn
    sat = np.where(mx > 0, delta / np.maximum(mx, 1e-9), 0.0)
    hue = np.zeros(len(rgb))
    nz = delta > 1e-9
    r, g, b = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    rmax = nz & (mx == r)
    gmax = nz & (mx == g) & ~rmax
    bmax = nz & ~rmax & ~gmax
    hue[rmax] = ((g - b)[rmax] / delta[rmax]) % 6.0
    hue[gmax] = (b - r)[gmax] / delta[gmax] + 2.0
    hue[bmax] = (r - g)[bmax] / delta[bmax] + 4.0
    hue /= 6.0
    hb = np.minimum((hue * HIST_BINS[0]).astype(int), HIST_BINS[0] - 1)
    sb = np.minimum((sat * HIST_BINS[1]).astype(int), HIST_BINS[1] - 1)
    vb = np.minimum((mx * HIST_BINS[2]).astype(int), HIST_BINS[2] - 1)
    flat = (hb * HIST_BINS[1] + sb) * HIST_BINS[2] + vb
    hist = np.bincount(flat, minlength=int(np.prod(HIST_BINS))).astype(np.float64)
    return hist / hist.sum()


@njit(cache=True)
def _gather_mask(mask, y0, y1, x0, x1, stride, depth, dmin, dmax):  # pragma: no cover - numba
    """Mask pixels on a ``stride`` grid of the box: (rows, cols, depths) of those with valid depth,
    and how many mask samples there were (valid depth or not)."""
    n_max = ((y1 - y0 + stride - 1) // stride) * ((x1 - x0 + stride - 1) // stride)
    ys = np.empty(n_max, dtype=np.int64)
    xs = np.empty(n_max, dtype=np.int64)
    ds = np.empty(n_max, dtype=np.float64)
    n, samples = 0, 0
    for v in range(y0, y1, stride):
        for u in range(x0, x1, stride):
            if not mask[v, u]:
                continue
            samples += 1
            d = depth[v, u]
            if d >= dmin and d <= dmax:  # rejects NaN too
                ys[n], xs[n], ds[n] = v, u, d
                n += 1
    return ys[:n], xs[:n], ds[:n], samples


@njit(cache=True)
def _hsv_histogram(rgb, ys, xs, nh, ns, nv):  # pragma: no cover - numba
    """Same bins as :func:`color_histogram`, straight from the image; also the mean colour."""
    hist = np.zeros(nh * ns * nv, dtype=np.float64)
    mean = np.zeros(3, dtype=np.float64)
    for n in range(len(ys)):
        r = rgb[ys[n], xs[n], 0] / 255.0
        g = rgb[ys[n], xs[n], 1] / 255.0
        b = rgb[ys[n], xs[n], 2] / 255.0
        mean[0] += r
        mean[1] += g
        mean[2] += b
        mx = max(r, g, b)
        delta = mx - min(r, g, b)
        sat = delta / mx if mx > 0 else 0.0
        hue = 0.0
        if delta > 1e-9:
            if mx == r:
                hue = ((g - b) / delta) % 6.0
            elif mx == g:
                hue = (b - r) / delta + 2.0
            else:
                hue = (r - g) / delta + 4.0
        hue /= 6.0
        hb = min(int(hue * nh), nh - 1)
        sb = min(int(sat * ns), ns - 1)
        vb = min(int(mx * nv), nv - 1)
        hist[(hb * ns + sb) * nv + vb] += 1.0
    if len(ys) > 0:
        hist /= len(ys)
        mean *= 255.0 / len(ys)
    return hist, mean


def histogram_similarity(a: np.ndarray, b: np.ndarray) -> float:
    """Histogram intersection in [0, 1]."""
    return float(np.minimum(a, b).sum())


_COLOR_NAMES = [  # hue centre (degrees) → name, for saturated colours
    (0, "red"), (25, "orange"), (55, "yellow"), (120, "green"), (180, "cyan"), (225, "blue"),
    (275, "purple"), (320, "pink"), (360, "red"),
]


def color_name(rgb: tuple[int, int, int]) -> str:
    """A plain colour word for a mean RGB colour (for descriptions and goal matching)."""
    h, s, v = colorsys.rgb_to_hsv(*(c / 255.0 for c in rgb))
    if v < 0.2:
        return "black"
    if s < 0.18:
        return "white" if v > 0.8 else ("gray" if v > 0.4 else "dark gray")
    deg = h * 360.0
    if 10 <= deg <= 45 and v < 0.65:
        return "brown"
    name = min(_COLOR_NAMES, key=lambda item: abs(item[0] - deg))[1]
    return name


def size_word(size: np.ndarray) -> str:
    m = float(np.max(size))
    return "small" if m < 0.35 else ("medium" if m < 1.2 else "large")


@dataclass
class Proposal:
    """One detection lifted to 3D."""

    category: str
    confidence: float
    points: np.ndarray  # (N, 3) voxel-downsampled world points
    keys: np.ndarray  # (N,) sorted packed voxel keys of ``points``
    histogram: np.ndarray
    mean_color: tuple[int, int, int]
    crop: np.ndarray | None
    view_score: float
    step: int

    @property
    def centroid(self) -> np.ndarray:
        return self.points.mean(axis=0)


_KEY_BIAS = 1 << 20  # object voxel keys are packed into one int64: 21 bits per axis


def _pack(keys: np.ndarray) -> np.ndarray:
    k = keys.astype(np.int64) + _KEY_BIAS
    return (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]


def _unpack(packed: np.ndarray) -> np.ndarray:
    mask = (1 << 21) - 1
    return np.stack([(packed >> 42) & mask, (packed >> 21) & mask, packed & mask], axis=1) - _KEY_BIAS


def voxel_keys(points: np.ndarray, voxel: float) -> np.ndarray:
    """Sorted packed keys of the distinct ``voxel``-sized cells the points fall into (a sort and a
    neighbour comparison: what ``np.unique`` gives, without its general machinery)."""
    keys = np.sort(_pack(np.floor(points / voxel)))
    if len(keys) < 2:
        return keys
    return keys[np.concatenate(([True], keys[1:] != keys[:-1]))]


def keys_to_points(keys: np.ndarray, voxel: float) -> np.ndarray:
    return (_unpack(keys) + 0.5) * voxel


# packed-key offsets of the 27 cells of a 3×3×3 neighbourhood (fields never borrow: keys are biased)
_NEIGHBOUR_OFFSETS = np.array(
    [(dx << 42) + (dy << 21) + dz for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)], dtype=np.int64
)


@njit(cache=True)
def _count_neighbourhood_hits(probe, keys, offsets):  # pragma: no cover - numba
    """How many ``probe`` keys have a key of the sorted ``keys`` among their 27 neighbours: a binary
    search per neighbour, stopping at the first hit (most probes of a match hit at once)."""
    n = len(keys)
    hits = 0
    for p in probe:
        for off in offsets:
            c = p + off
            lo, hi = 0, n
            while lo < hi:
                mid = (lo + hi) // 2
                if keys[mid] < c:
                    lo = mid + 1
                else:
                    hi = mid
            if lo < n and keys[lo] == c:
                hits += 1
                break
    return hits


@njit(cache=True)
def _union_sorted(a, b):  # pragma: no cover - numba
    """Union of two sorted arrays of distinct keys, sorted (what ``np.union1d`` gives, in one
    linear merge instead of a sort of both)."""
    out = np.empty(len(a) + len(b), dtype=np.int64)
    i, j, n = 0, 0, 0
    while i < len(a) and j < len(b):
        if a[i] < b[j]:
            out[n] = a[i]
            i += 1
        elif b[j] < a[i]:
            out[n] = b[j]
            j += 1
        else:
            out[n] = a[i]
            i += 1
            j += 1
        n += 1
    while i < len(a):
        out[n] = a[i]
        i += 1
        n += 1
    while j < len(b):
        out[n] = b[j]
        j += 1
        n += 1
    return out[:n]


def union_keys(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sorted union of two sorted packed-key arrays without duplicates (equal to ``np.union1d``)."""
    return _union_sorted(np.ascontiguousarray(a, dtype=np.int64), np.ascontiguousarray(b, dtype=np.int64))


def neighbourhood_overlap(probe: np.ndarray, keys: np.ndarray) -> float:
    """Fraction of ``probe`` keys with a key of the sorted ``keys`` in their 3×3×3 neighbourhood."""
    if len(probe) == 0 or len(keys) == 0:
        return 0.0
    hits = _count_neighbourhood_hits(
        np.ascontiguousarray(probe, dtype=np.int64), np.ascontiguousarray(keys, dtype=np.int64), _NEIGHBOUR_OFFSETS
    )
    return float(hits / len(probe))


def neighbourhood_overlap_numpy(probe: np.ndarray, keys: np.ndarray) -> float:
    """The same fraction by one vectorised search of all 27·N neighbours (the reference the compiled
    version is tested against; ~20× slower on a 400-key probe)."""
    if len(probe) == 0 or len(keys) == 0:
        return 0.0
    cand = (probe[:, None] + _NEIGHBOUR_OFFSETS[None, :]).ravel()
    pos = np.minimum(np.searchsorted(keys, cand), len(keys) - 1)
    hit = (keys[pos] == cand).reshape(len(probe), -1).any(axis=1)
    return float(hit.mean())


def _largest_depth_segment(depths: np.ndarray) -> np.ndarray:
    """Boolean mask of the values in the largest cluster of sorted depths split at gaps."""
    order = np.argsort(depths)
    sd = depths[order]
    cuts = np.nonzero(np.diff(sd) > DEPTH_GAP_M)[0] + 1
    bounds = np.concatenate([[0], cuts, [len(sd)]])
    sizes = np.diff(bounds)
    best = int(np.argmax(sizes))
    keep = np.zeros(len(depths), dtype=bool)
    keep[order[bounds[best] : bounds[best + 1]]] = True
    return keep


def make_proposal(det: Detection, obs: Observation, config: MappingConfig) -> Proposal | None:
    """Back-project a detection's mask; None when too few valid depth points remain."""
    if det.mask.shape != obs.depth.shape:
        raise ValueError(f"detection mask {det.mask.shape} does not match the depth image {obs.depth.shape}")
    h, w = obs.depth.shape
    # the box comes from the backend: clamp it to the image (the compiled gather does no bounds checks)
    x0, y0, x1, y1 = (int(v) for v in det.bbox)
    x0, x1 = max(0, min(x0, w)), max(0, min(x1, w))
    y0, y1 = max(0, min(y0, h)), max(0, min(y1, h))
    if x1 <= x0 or y1 <= y0:
        return None
    # stride the bbox first, so a 1280² mask costs what a 100² one does
    stride = max(1, int(np.floor(np.sqrt((y1 - y0) * (x1 - x0) / config.max_points_per_detection))))
    ys, xs, d, samples = _gather_mask(
        np.ascontiguousarray(det.mask), y0, y1, x0, x1, stride, obs.depth, float(config.min_depth_m), float(config.max_depth_m)
    )
    area = samples * stride * stride  # mask pixels (estimated when strided)
    if len(d) < config.min_object_points:
        return None
    keep = _largest_depth_segment(d)
    ys, xs, d = ys[keep], xs[keep], d[keep]
    if len(d) < config.min_object_points:
        return None
    k = obs.intrinsics
    cam = np.stack([(xs - k.cx) / k.fx * d, (ys - k.cy) / k.fy * d, d], axis=1)
    world = cam @ obs.camera_pose[:3, :3].T + obs.camera_pose[:3, 3]
    keys = voxel_keys(world, config.object_voxel_m)
    points = keys_to_points(keys, config.object_voxel_m)
    hist, mean_rgb = _hsv_histogram(np.ascontiguousarray(obs.rgb), ys, xs, *HIST_BINS)
    mean = tuple(int(c) for c in mean_rgb.round())
    pad_x, pad_y = max(2, (x1 - x0) // 8), max(2, (y1 - y0) // 8)
    crop = obs.rgb[max(0, y0 - pad_y) : min(h, y1 + pad_y), max(0, x0 - pad_x) : min(w, x1 + pad_x)]
    # a good view: large in the image, confident, not cut by the image border
    touches = x0 <= 0 or y0 <= 0 or x1 >= w or y1 >= h
    score = float(det.confidence) * (area / (h * w)) * (0.5 if touches else 1.0)
    return Proposal(
        category=det.category,
        confidence=float(det.confidence),
        points=points,
        keys=keys,
        histogram=hist,
        mean_color=mean,  # type: ignore[arg-type]
        crop=downscale(crop, config.best_view_size),
        view_score=score,
        step=obs.step,
    )


# --------------------------------------------------------------------------------------------------
# Objects
# --------------------------------------------------------------------------------------------------


_BOX_QUANTILES = np.array([1.0, 99.0]) / 100.0


def robust_box(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 1st and 99th percentiles of (N, 3) finite points per axis, bit for bit what
    ``np.percentile(points, [1, 99], axis=0)`` gives (its "linear" method: the two order statistics
    around (N−1)·q and numpy's lerp), from one partition instead of its general machinery."""
    n = len(points)
    virtual = (n - 1) * _BOX_QUANTILES
    below = np.floor(virtual).astype(np.intp)
    above = np.minimum(below + 1, n - 1)
    gamma = (virtual - below)[:, None]
    part = np.partition(points, np.unique(np.concatenate([below, above])), axis=0)
    a, b = part[below], part[above]
    diff = b - a
    out = a + diff * gamma
    np.subtract(b, diff * (1 - gamma), out=out, where=np.broadcast_to(gamma >= 0.5, out.shape))
    return out[0], out[1]


@dataclass
class _Object:
    object_id: int
    points: np.ndarray
    keys: np.ndarray  # sorted packed voxel keys of ``points``
    histogram: np.ndarray
    color_sum: np.ndarray
    votes: dict[str, float]
    confidence: float
    num_detections: int
    first_seen_step: int
    last_seen_step: int
    best_view: np.ndarray | None
    best_view_score: float
    views: list[tuple[int, int]] = field(default_factory=list)
    misses: int = 0
    bbox_min: np.ndarray = field(default_factory=lambda: np.zeros(3))
    bbox_max: np.ndarray = field(default_factory=lambda: np.zeros(3))
    centroid: np.ndarray = field(default_factory=lambda: np.zeros(3))
    diagonal: float = 0.0
    category: str = ""
    version: int = 0  # counts merges: a snapshot of an unchanged version is reused

    def refresh(self) -> None:
        """Re-derive the robust box, centre, size and voted category after a change."""
        if len(self.points) >= 20:
            self.bbox_min, self.bbox_max = robust_box(self.points)
        else:
            self.bbox_min, self.bbox_max = self.points.min(axis=0), self.points.max(axis=0)
        self.centroid = (self.bbox_min + self.bbox_max) / 2.0
        self.diagonal = float(np.linalg.norm(self.bbox_max - self.bbox_min))
        self.category = max(self.votes.items(), key=lambda kv: kv[1])[0]

    @property
    def mean_color(self) -> tuple[int, int, int]:
        c = self.color_sum / max(self.num_detections, 1)
        return (round(c[0]), round(c[1]), round(c[2]))


@dataclass
class _Gate:
    """What association's distance gate reads, as arrays in the objects' insertion order."""

    objects: list[_Object]
    centres: np.ndarray  # (N, 3)
    diagonals: np.ndarray  # (N,)
    histograms: np.ndarray  # (N, 72)
    rows: dict[int, int]  # object id → row


def _box_iou(amin: np.ndarray, amax: np.ndarray, bmin: np.ndarray, bmax: np.ndarray, pad: float) -> float:
    amin, amax, bmin, bmax = amin - pad, amax + pad, bmin - pad, bmax + pad
    inter = np.prod(np.maximum(np.minimum(amax, bmax) - np.maximum(amin, bmin), 0.0))
    union = np.prod(amax - amin) + np.prod(bmax - bmin) - inter
    return float(inter / union) if union > 0 else 0.0


class SemanticMap:
    """M_sem: the persistent library of fused objects."""

    def __init__(self, config: MappingConfig) -> None:
        self.config = config
        self._objects: dict[int, _Object] = {}
        self._next_id = 0
        self._rng = np.random.default_rng(0)
        self._cached: list[MapObject] | None = None
        self._floor_centroids: np.ndarray | None = None  # (N, 2) x–z of _cached, same order
        self._gate: _Gate | None = None  # association gate arrays, rebuilt when objects come or go
        self._snapshots: dict[int, tuple[int, MapObject, tuple[str, ...]]] = {}  # id → (version, MapObject, words)

    def reset(self) -> None:
        self._cached = None
        self._floor_centroids = None
        self._gate = None
        self._snapshots = {}
        self._objects.clear()
        self._next_id = 0
        self._rng = np.random.default_rng(0)

    def __len__(self) -> int:
        return len(self._objects)

    # --- association -----------------------------------------------------------------------------
    def _score(
        self, prop: Proposal, obj: _Object, pmin: np.ndarray, pmax: np.ndarray, probe: np.ndarray,
        visual: float | None = None,
    ) -> float:
        """Association score of a proposal and a nearby object (−1 when the colours disagree or
        the score could not reach the threshold whatever the overlap: the cheap tests go first).
        ``visual``: their histogram similarity when already computed."""
        cfg = self.config
        if visual is None:
            visual = histogram_similarity(prop.histogram, obj.histogram)
        if visual < cfg.min_visual_similarity:
            return -1.0
        w = cfg.association_overlap_weight
        penalty = CATEGORY_MISMATCH_PENALTY if prop.category != obj.category else 0.0
        if w + (1.0 - w) * visual - penalty < cfg.association_threshold:
            return -1.0
        iou = _box_iou(pmin, pmax, obj.bbox_min, obj.bbox_max, cfg.object_voxel_m)
        spatial = iou if iou >= 0.999 else max(iou, neighbourhood_overlap(probe, obj.keys))
        if spatial <= 0.0:
            return 0.0
        return w * spatial + (1.0 - w) * visual - penalty

    def associate(self, prop: Proposal) -> int | None:
        """Id of the object the proposal belongs to, or None. Only objects whose centre lies within
        ``association_distance_m`` plus both half diagonals are scored (one vectorised gate)."""
        if not self._objects:
            return None
        cfg = self.config
        pmin, pmax = prop.points.min(axis=0), prop.points.max(axis=0)
        gate = self._gate_arrays()
        objs = gate.objects
        reach = cfg.association_distance_m + 0.5 * (gate.diagonals + float(np.linalg.norm(pmax - pmin)))
        near = np.nonzero(np.linalg.norm(gate.centres - (pmin + pmax) / 2.0, axis=1) <= reach)[0]
        # histogram intersections of all near objects at once (row sums equal the 1-D sums)
        visuals = np.minimum(gate.histograms[near], prop.histogram).sum(axis=1)
        probe = prop.keys if len(prop.keys) <= 400 else prop.keys[:: len(prop.keys) // 400 + 1]
        best, best_score = None, cfg.association_threshold
        for n, visual in zip(near, visuals):
            obj = objs[int(n)]
            score = self._score(prop, obj, pmin, pmax, probe, float(visual))
            if score >= best_score:
                best, best_score = obj.object_id, score
        return best

    def _gate_arrays(self) -> _Gate:
        """Objects in insertion order with their centres and diagonals as arrays: built once after
        objects were added or removed, and patched row by row by merges (not per proposal)."""
        if self._gate is None:
            objs = list(self._objects.values())
            self._gate = _Gate(
                objs, np.array([o.centroid for o in objs]), np.array([o.diagonal for o in objs]),
                np.array([o.histogram for o in objs]), {o.object_id: n for n, o in enumerate(objs)},
            )
        return self._gate

    def _merge(self, obj: _Object, prop: Proposal, view: tuple[int, int]) -> None:
        cfg = self.config
        keys = union_keys(obj.keys, prop.keys)
        if len(keys) > cfg.max_points_per_object:
            keys = keys[np.sort(self._rng.choice(len(keys), cfg.max_points_per_object, replace=False))]
        obj.keys = keys
        obj.points = keys_to_points(keys, cfg.object_voxel_m)
        n = obj.num_detections
        obj.histogram = (obj.histogram * n + prop.histogram) / (n + 1)
        obj.color_sum = obj.color_sum + np.asarray(prop.mean_color, dtype=np.float64)
        obj.votes[prop.category] = obj.votes.get(prop.category, 0.0) + prop.confidence
        obj.confidence = max(obj.confidence, prop.confidence)
        obj.num_detections = n + 1
        obj.last_seen_step = prop.step
        obj.misses = 0
        obj.views.append(view)
        if prop.view_score > obj.best_view_score:
            obj.best_view, obj.best_view_score = prop.crop, prop.view_score
        obj.refresh()
        obj.version += 1
        if self._gate is not None:
            row = self._gate.rows[obj.object_id]
            self._gate.centres[row] = obj.centroid
            self._gate.diagonals[row] = obj.diagonal
            self._gate.histograms[row] = obj.histogram

    def _new(self, prop: Proposal, view: tuple[int, int]) -> _Object:
        obj = _Object(
            object_id=self._next_id,
            points=prop.points,
            keys=prop.keys,
            histogram=prop.histogram,
            color_sum=np.asarray(prop.mean_color, dtype=np.float64),
            votes={prop.category: prop.confidence},
            confidence=prop.confidence,
            num_detections=1,
            first_seen_step=prop.step,
            last_seen_step=prop.step,
            best_view=prop.crop,
            best_view_score=prop.view_score,
            views=[view],
        )
        obj.refresh()
        self._objects[obj.object_id] = obj
        self._gate = None
        self._next_id += 1
        return obj

    def update(self, observations: list[Observation], detections: list[list[Detection]]) -> None:
        """Fuse one step's detections; then count misses and prune spurious one-offs."""
        self._cached = None
        self._floor_centroids = None
        seen: set[int] = set()
        for obs, dets in zip(observations, detections):
            for det in dets:
                prop = make_proposal(det, obs, self.config)
                if prop is None:
                    continue
                oid = self.associate(prop)
                view = (obs.step, obs.view_index)
                if oid is None:
                    seen.add(self._new(prop, view).object_id)
                else:
                    self._merge(self._objects[oid], prop, view)
                    seen.add(oid)
        self._count_misses(observations, seen)

    # --- pruning ---------------------------------------------------------------------------------
    def _clearly_visible(self, objs: list[_Object], obs: Observation) -> np.ndarray:
        """Per object: a detector could not have missed it in this view — its whole box projects
        inside the image (5 % margin), in range, at least 20 px across, and the depth at its centre
        pixel shows the object itself (within its half size), not something in front of it."""
        cfg = self.config
        k = obs.intrinsics
        t_cam_world = np.linalg.inv(obs.camera_pose)
        lo = np.array([o.bbox_min for o in objs])
        hi = np.array([o.bbox_max for o in objs])
        centres = (lo + hi) / 2.0
        extent = np.max(hi - lo, axis=1)
        corners = np.stack([np.where(np.array(bits, bool), hi, lo) for bits in np.ndindex(2, 2, 2)], axis=1)
        pc = corners @ t_cam_world[:3, :3].T + t_cam_world[:3, 3]  # (N, 8, 3)
        z = pc[..., 2]
        ok = np.all((z > cfg.min_depth_m) & (z <= cfg.max_depth_m), axis=1)
        zs = np.where(z > cfg.min_depth_m, z, 1.0)
        u = k.fx * pc[..., 0] / zs + k.cx
        v = k.fy * pc[..., 1] / zs + k.cy
        ok &= np.all((u >= 0.05 * k.width) & (u < 0.95 * k.width) & (v >= 0.05 * k.height) & (v < 0.95 * k.height), axis=1)
        ok &= (u.max(axis=1) - u.min(axis=1) >= 20.0) | (v.max(axis=1) - v.min(axis=1) >= 20.0)
        cc = centres @ t_cam_world[:3, :3].T + t_cam_world[:3, 3]
        zc = np.where(cc[:, 2] > cfg.min_depth_m, cc[:, 2], 1.0)
        ui = np.clip((k.fx * cc[:, 0] / zc + k.cx).astype(int), 0, k.width - 1)
        vi = np.clip((k.fy * cc[:, 1] / zc + k.cy).astype(int), 0, k.height - 1)
        d = obs.depth[vi, ui].astype(np.float64)
        with np.errstate(invalid="ignore"):
            ok &= np.isfinite(d) & (d > 0) & (np.abs(d - zc) <= np.maximum(0.3, 0.5 * extent))
        return ok

    def _count_misses(self, observations: list[Observation], seen: set[int]) -> None:
        cfg = self.config
        objs = [o for oid, o in self._objects.items() if oid not in seen]
        if not objs:
            return
        visible = np.zeros(len(objs), dtype=bool)
        for obs in observations:
            visible |= self._clearly_visible(objs, obs)
        for obj, vis in zip(objs, visible):
            if vis:
                obj.misses += 1
            if obj.num_detections <= cfg.prune_max_detections and obj.misses >= cfg.prune_min_misses:
                del self._objects[obj.object_id]
                self._gate = None

    # --- output ----------------------------------------------------------------------------------
    def point_bytes(self) -> int:
        """Bytes held by the objects' point sets and best-view crops (for memory reports)."""
        return sum(
            o.points.nbytes + o.keys.nbytes + (o.best_view.nbytes if o.best_view is not None else 0)
            for o in self._objects.values()
        )

    def objects(self) -> list[MapObject]:
        """Snapshot of M_sem with descriptions (cached until the next update)."""
        if self._cached is None:
            self._cached = self._snapshot()
        return list(self._cached)

    def _snapshot(self) -> list[MapObject]:
        """One MapObject per object, nearest-first neighbour words in its description. An object
        whose version and neighbour words did not change since the last snapshot keeps its
        MapObject (nothing in it changed); the others are built afresh."""
        objs = list(self._objects.values())
        if not objs:
            self._snapshots = {}
            return []
        xz = np.array([o.centroid[[0, 2]] for o in objs])
        dist = np.linalg.norm(xz[:, None, :] - xz[None, :, :], axis=2)
        orders = np.argsort(dist, axis=1, kind="stable")
        radius = self.config.neighbour_radius_m
        out: list[MapObject] = []
        snapshots: dict[int, tuple[int, MapObject]] = {}
        for n, o in enumerate(objs):
            cats = self._near_categories(o.category, (objs[i].category for i in orders[n] if i != n and dist[n, i] <= radius))
            previous = self._snapshots.get(o.object_id)
            if previous is not None and previous[0] == o.version and previous[2] == cats:
                m = previous[1]
            else:
                m = self._to_map_object(o)
                m.description = self._describe_text(m, cats)
            snapshots[o.object_id] = (o.version, m, cats)
            out.append(m)
        self._snapshots = snapshots
        return out

    def floor_centroids(self) -> np.ndarray:
        """(N, 2) floor coordinates (x, z) of the centroids of :meth:`objects`, in its order; kept
        until the next update (frontier context asks for them once per frontier)."""
        if self._floor_centroids is None or self._cached is None:
            objs = self.objects()
            self._floor_centroids = np.array([o.centroid[[0, 2]] for o in objs]).reshape(len(objs), 2)
        return self._floor_centroids

    @staticmethod
    def _to_map_object(o: _Object) -> MapObject:
        return MapObject(
            object_id=o.object_id,
            category=o.category,
            confidence=o.confidence,
            centroid=o.centroid.copy(),
            bbox_min=o.bbox_min.copy(),
            bbox_max=o.bbox_max.copy(),
            num_points=len(o.points),
            num_detections=o.num_detections,
            category_votes=dict(o.votes),
            mean_color=o.mean_color,
            best_view=o.best_view,
            first_seen_step=o.first_seen_step,
            last_seen_step=o.last_seen_step,
        )

    @staticmethod
    def neighbours(obj: MapObject, others: list[MapObject], radius_m: float) -> list[MapObject]:
        """Other objects within ``radius_m`` (floor distance), nearest first."""
        if not others:
            return []
        centres = np.array([o.centroid[[0, 2]] for o in others])
        d = np.linalg.norm(centres - obj.centroid[[0, 2]], axis=1)
        order = np.argsort(d, kind="stable")
        return [others[i] for i in order if d[i] <= radius_m and others[i].object_id != obj.object_id]

    def describe(self, obj: MapObject, others: list[MapObject] | None = None) -> str:
        """"a red chair (0.5×0.9×0.5 m, medium) near the table and bed" — category, colour, size and
        room context from the nearest other objects."""
        if others is None:
            others = self.objects()
        return self._describe_with(obj, self.neighbours(obj, others, self.config.neighbour_radius_m))

    @classmethod
    def _describe_with(cls, obj: MapObject, near: list[MapObject]) -> str:
        return cls._describe_text(obj, cls._near_categories(obj.category, (o.category for o in near)))

    @staticmethod
    def _near_categories(own: str, near: Iterable[str]) -> tuple[str, ...]:
        """The first three distinct categories other than ``own`` among ``near`` (nearest first)."""
        cats: list[str] = []
        for category in near:
            if category != own and category not in cats:
                cats.append(category)
                if len(cats) == 3:
                    break
        return tuple(cats)

    @staticmethod
    def _describe_text(obj: MapObject, cats: tuple[str, ...]) -> str:
        size = obj.size
        dims = "×".join(f"{v:.1f}" for v in (size[0], size[1], size[2]))
        text = f"a {color_name(obj.mean_color)} {obj.category} ({dims} m, {size_word(size)})"
        if cats:
            near = cats[0] if len(cats) == 1 else ", ".join(cats[:-1]) + " and " + cats[-1]
            text += f" near the {near}"
        return text
