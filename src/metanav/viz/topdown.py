"""Top-down episode maps like the paper's Figures 1 and 7.

Drawn from what the agent built (``MapSnapshot``: occupancy, frontiers, objects) and what the harness
measured (the trajectory, where reflection fired, the Avoid / Try advice), plus the goal from the
episode. Where the environment offers its true floor plan (``env.floor_plan()``, embedded houses) it
is drawn underneath, so one sees what the agent had not explored.

Map convention (same as :class:`~metanav.agent.base.MapSnapshot`): ``grid[row, col]`` covers world
``x = origin_x + col·res``, ``z = origin_z + row·res``; the picture has x to the right and z down.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from metanav.agent.base import MapSnapshot
from metanav.types import Episode
from metanav.viz.files import stem_for

FloorPlan = tuple[np.ndarray, tuple[float, float], float]  # image (H, W[, 3]), origin (x, z), metres/cell


def episode_stem(index: int, episode: Episode) -> str:
    """A safe file stem for an episode's pictures: ``0003_<scene>_<episode id>``."""
    return stem_for(index, str(episode.scene_id), str(episode.episode_id))


def _extent(shape: Sequence[int], origin_xz: Sequence[float], res: float) -> list[float]:
    h, w = shape[0], shape[1]
    x0, z0 = float(origin_xz[0]), float(origin_xz[1])
    return [x0, x0 + w * res, z0 + h * res, z0]


def occupancy_rgba(occupancy: np.ndarray, over_plan: bool) -> np.ndarray:
    """(H, W, 4) float RGBA: unknown grey (transparent over a floor plan), free light blue, occupied dark."""
    occ = np.asarray(occupancy)
    rgba = np.zeros(occ.shape + (4,), dtype=np.float32)
    rgba[occ < 0] = (0.85, 0.85, 0.85, 0.0 if over_plan else 1.0)
    rgba[occ == 0] = (0.62, 0.80, 0.97, 0.55 if over_plan else 1.0)
    rgba[occ > 0] = (0.15, 0.15, 0.2, 0.75 if over_plan else 1.0)
    return rgba


def plan_rgb(plan: np.ndarray) -> np.ndarray:
    """A floor plan image as RGB floats: boolean/integer grids as navigable = white, other = grey."""
    img = np.asarray(plan)
    if img.ndim == 3:
        return img.astype(np.float32) / (255.0 if img.dtype == np.uint8 else 1.0)
    if img.dtype == np.bool_ or img.max() <= 1:
        out = np.full(img.shape + (3,), 0.45, dtype=np.float32)
        out[img.astype(bool)] = 0.97
        return out
    g = img.astype(np.float32) / 255.0
    return np.stack([g, g, g], axis=-1)


def _finite(values: Any) -> bool:
    """Whether ``values`` are numbers, all finite (a mark at NaN or None cannot be placed)."""
    try:
        return bool(np.all(np.isfinite(np.asarray(values, dtype=np.float64))))
    except (TypeError, ValueError):
        return False


def category_color(category: str) -> tuple[float, float, float]:
    """A stable colour per category (hash → hue)."""
    import colorsys

    h = (zlib.crc32(category.encode()) % 360) / 360.0
    return colorsys.hsv_to_rgb(h, 0.75, 0.85)


def finite_points(points: Any) -> np.ndarray:
    """(N, 3) float array of the points of ``points`` that are three finite numbers; the rest (NaN,
    None, a short or malformed entry) are dropped, since no picture can place them."""
    kept: list[list[float]] = []
    for p in points if points is not None else ():
        try:
            xyz = [float(v) for v in p]
        except (TypeError, ValueError):
            continue
        if len(xyz) >= 3 and all(np.isfinite(xyz[:3])):
            kept.append(xyz[:3])
    return np.asarray(kept, dtype=np.float64).reshape(-1, 3)


def chain_trajectory(records: Sequence[Any]) -> tuple[np.ndarray, list[int | None]]:
    """The episode's path as one (N, 3) array, and where in it each subtask starts.

    GOAT subtasks chain: a later subtask's trajectory begins where the previous one ended, so its
    first point is that previous end and is not repeated. A subtask that made no step (its goal was
    already reached where the last one stopped) therefore adds no point and starts at the path's
    last point. The start is ``None`` only while the path is still empty (nothing to mark)."""
    points: list[np.ndarray] = []
    count = 0
    starts: list[int | None] = []
    for rec in records:
        traj = finite_points(getattr(rec, "trajectory", None))
        if count == 0:
            starts.append(0 if len(traj) else None)
        else:
            starts.append(count - 1)
            traj = traj[1:]
        points.append(traj)
        count += len(traj)
    return (np.concatenate(points) if points else np.zeros((0, 3))), starts


@dataclass
class Label:
    """A text to place near a point (world x, z) without covering another label; ``priority``
    orders who gets the free spot first (lower first)."""

    x: float
    z: float
    text: str
    color: str = "#222222"
    priority: int = 5
    bold: bool = False


LABEL_FONT_PT = 7.0
# Offsets tried around a mark, in points: right, left, above, below, then the diagonals.
LABEL_OFFSETS = ((5, 3), (-5, 3), (0, 8), (0, -10), (6, -9), (-6, -9), (6, 10), (-6, 10))


def place_labels(ax: Any, labels: Sequence[Label]) -> int:
    """Draw ``labels`` where they overlap no earlier label; returns how many had no free place
    (those are left out rather than drawn on top of another). Call after the limits are set."""
    fig = ax.figure
    ax.apply_aspect()
    px_per_pt = fig.dpi / 72.0
    taken: list[tuple[float, float, float, float]] = []
    skipped = 0
    for lab in sorted(labels, key=lambda item: item.priority):
        cx, cy = ax.transData.transform((lab.x, lab.z))
        w = 0.62 * LABEL_FONT_PT * px_per_pt * len(lab.text) + 3
        h = LABEL_FONT_PT * px_per_pt * 1.25
        for dx, dy in LABEL_OFFSETS:
            ox, oy = dx * px_per_pt, dy * px_per_pt
            x0 = cx + ox - (w if dx < 0 else (w / 2 if dx == 0 else 0))
            y0 = cy + oy - h / 2
            box = (x0, y0, x0 + w, y0 + h)
            if all(box[2] < b[0] or box[0] > b[2] or box[3] < b[1] or box[1] > b[3] for b in taken):
                taken.append(box)
                ha = "right" if dx < 0 else ("center" if dx == 0 else "left")
                ax.annotate(lab.text, (lab.x, lab.z), xytext=(dx, dy), textcoords="offset points", ha=ha, va="center",
                            fontsize=LABEL_FONT_PT, color=lab.color, weight="bold" if lab.bold else "normal", zorder=9,
                            bbox={"boxstyle": "round,pad=0.12", "fc": "white", "ec": "none", "alpha": 0.75})
                break
        else:
            skipped += 1
    return skipped


def _draw_trajectory(ax: Any, fig: Figure, points: np.ndarray, starts: Sequence[int | None]) -> list[Label]:
    if len(points) >= 2:
        xz = points[:, [0, 2]]
        segs = np.stack([xz[:-1], xz[1:]], axis=1)
        lc = LineCollection(segs, cmap="viridis", linewidths=2.4, zorder=5)
        lc.set_array(np.arange(len(segs), dtype=float))
        ax.add_collection(lc)
        cbar = fig.colorbar(lc, ax=ax, fraction=0.035, pad=0.02)
        cbar.set_label("step")
    if len(points):
        ax.plot(points[0, 0], points[0, 2], "o", color="#2ca02c", ms=9, mec="k", zorder=7, label="start")
        ax.plot(points[-1, 0], points[-1, 2], "s", color="#ffbf00", ms=8, mec="k", zorder=7, label="end")
    labels = [Label(float(points[0, 0]), float(points[0, 2]), "start", "#1a6e1a", 1)] if len(points) else []
    for k, s in enumerate(starts[1:], start=2):
        if s is None:
            continue
        ax.plot(points[s, 0], points[s, 2], "o", color="white", ms=6, mec="k", zorder=7)
        labels.append(Label(float(points[s, 0]), float(points[s, 2]), f"subtask {k} starts", "#000000", 2))
    return labels


def _draw_map(ax: Any, snapshot: MapSnapshot | None, floor_plan: FloorPlan | None) -> None:
    if floor_plan is not None and _finite(_extent(np.asarray(floor_plan[0]).shape, floor_plan[1], floor_plan[2])):
        img, origin, res = floor_plan
        ax.imshow(plan_rgb(img), extent=_extent(np.asarray(img).shape, origin, res), interpolation="nearest", zorder=0)
    if snapshot is not None and snapshot.occupancy is not None and np.asarray(snapshot.occupancy).size:
        occ = np.asarray(snapshot.occupancy)
        if not _finite(_extent(occ.shape, snapshot.origin_xz, snapshot.resolution_m)):
            return
        ax.imshow(occupancy_rgba(occ, floor_plan is not None), extent=_extent(occ.shape, snapshot.origin_xz, snapshot.resolution_m), interpolation="nearest", zorder=1)


def _draw_frontiers_objects(ax: Any, snapshot: MapSnapshot | None) -> list[Label]:
    """Frontier boxes and centroids (labelled ``F<id>``) and the map's objects (coloured by
    category; each category named once, at its first object)."""
    if snapshot is None:
        return []
    labels: list[Label] = []
    for f in snapshot.frontiers:
        lo, hi = np.asarray(f.extent_min, dtype=np.float64), np.asarray(f.extent_max, dtype=np.float64)
        if not (_finite(f.centroid) and _finite(lo) and _finite(hi)):
            continue
        ax.add_patch(Rectangle((lo[0], lo[2]), max(hi[0] - lo[0], 0.1), max(hi[2] - lo[2], 0.1),
                               fill=False, ec="#ff7f0e", lw=1.2, zorder=3))
        ax.plot(f.centroid[0], f.centroid[2], "+", color="#ff7f0e", ms=7, zorder=3)
        labels.append(Label(float(f.centroid[0]), float(f.centroid[2]), f"F{f.region_id}", "#b35900", 6))
    named: set[str] = set()
    for obj in snapshot.objects:
        c = obj.centroid
        if not _finite(c):
            continue
        ax.plot(c[0], c[2], "o", color=category_color(obj.category), ms=4.5, mec="k", mew=0.4, zorder=4)
        if obj.category not in named:
            named.add(obj.category)
            labels.append(Label(float(c[0]), float(c[2]), obj.category, "#333333", 8))
    return labels


def _draw_goals(ax: Any, episode: Episode, records: Sequence[Any]) -> list[Label]:
    labels: list[Label] = []
    for i, subtask in enumerate(episode.subtasks):
        for goal in subtask.goals:
            p = np.asarray(goal.position, dtype=np.float64)
            if not _finite(p):
                continue
            ax.plot(p[0], p[2], "*", color="#d62728", ms=14, mec="k", mew=0.6, zorder=6)
            name = f"goal {i + 1}: {subtask.category}" if len(episode.subtasks) > 1 else f"goal: {subtask.category}"
            labels.append(Label(float(p[0]), float(p[2]), name, "#a4161a", 0, bold=True))
            vps = finite_points(goal.view_points)
            if len(vps):
                ax.plot(vps[:, 0], vps[:, 2], ".", color="#d62728", ms=2.5, alpha=0.6, zorder=2)
    return labels


def _draw_reflections(ax: Any, records: Sequence[Any], snapshot: MapSnapshot | None) -> None:
    frontier_at = {f.region_id: f.centroid for f in (snapshot.frontiers if snapshot else []) if _finite(f.centroid)}
    for rec in records:
        for p in finite_points(rec.reflection_points):
            ax.plot(p[0], p[2], "^", color="#e377c2", ms=10, mec="k", zorder=8)
        for refl in rec.reflections:
            if not isinstance(refl, dict):
                continue
            for region in refl.get("avoid_regions") or []:
                if not (isinstance(region, (list, tuple)) and len(region) == 3 and _finite(region)):
                    continue
                x, z, r = (float(v) for v in region)
                ax.add_patch(Circle((x, z), max(r, 0.2), color="#d62728", alpha=0.18, zorder=2))
                ax.add_patch(Circle((x, z), max(r, 0.2), fill=False, ec="#d62728", ls="--", lw=1, zorder=2))
            for fid in refl.get("try_frontier_ids", []):
                if fid in frontier_at:
                    c = frontier_at[fid]
                    ax.add_patch(Circle((c[0], c[2]), 0.6, fill=False, ec="#2ca02c", lw=1.6, ls="-.", zorder=3))


def _legend(ax: Any) -> None:
    """The legend in words, beside the map (no mark is left unexplained)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Line2D([], [], marker="o", color="#2ca02c", ls="", mec="k", label="start of the episode"),
        Line2D([], [], marker="o", color="white", ls="", mec="k", label="where a later subtask starts"),
        Line2D([], [], marker="s", color="#ffbf00", ls="", mec="k", label="where the agent ended"),
        Line2D([], [], color="#21918c", lw=2.4, label="path (colour = step, see bar)"),
        Line2D([], [], marker="*", color="#d62728", ls="", ms=10, mec="k", label="goal object"),
        Line2D([], [], marker=".", color="#d62728", ls="", label="goal view points (success area)"),
        Line2D([], [], marker="+", color="#ff7f0e", ls="", label="frontier F<id> (box = its extent)"),
        Line2D([], [], marker="o", color="#888", ls="", ms=4, mec="k", label="object in the agent's map"),
        Line2D([], [], marker="^", color="#e377c2", ls="", mec="k", label="reflection fired here"),
        Patch(fc=(0.84, 0.15, 0.16, 0.18), ec="#d62728", ls="--", label="Avoid region (reflection)"),
        Line2D([], [], color="#2ca02c", ls="-.", label="Try frontier (reflection)"),
        Patch(fc=(0.62, 0.80, 0.97), ec="none", label="free space the agent mapped"),
        Patch(fc=(0.15, 0.15, 0.2), ec="none", label="obstacles the agent mapped"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.17, 1.0), fontsize=7.5, frameon=False)


def _bounds(points: np.ndarray, snapshot: MapSnapshot | None, episode: Episode, floor_plan: FloorPlan | None) -> tuple[float, float, float, float]:
    xs: list[float] = list(points[:, 0]) if len(points) else []
    zs: list[float] = list(points[:, 2]) if len(points) else []
    for s in episode.subtasks:
        for g in s.goals:
            if _finite(g.position):
                xs.append(float(g.position[0]))
                zs.append(float(g.position[2]))
    grids = []
    if floor_plan is not None:
        grids.append((np.asarray(floor_plan[0]).shape, floor_plan[1], floor_plan[2]))
    if snapshot is not None and snapshot.occupancy is not None:
        grids.append((np.asarray(snapshot.occupancy).shape, snapshot.origin_xz, snapshot.resolution_m))
    for shape, origin, res in grids:
        e = _extent(shape, origin, res)
        if not _finite(e):
            continue
        xs += [e[0], e[1]]
        zs += [e[3], e[2]]
    if not xs:
        return (-1.0, 1.0, -1.0, 1.0)
    pad = 0.5
    return (min(xs) - pad, max(xs) + pad, min(zs) - pad, max(zs) + pad)


def draw_episode_map(
    path: Path,
    episode: Episode,
    records: Sequence[Any],
    snapshot: MapSnapshot | None,
    floor_plan: FloorPlan | None = None,
) -> Path:
    """Write the top-down PNG of one episode (all its subtasks) to ``path``."""
    if not records:
        raise ValueError(f"no records to draw for episode {episode.episode_id!r}")
    points, starts = chain_trajectory(records)
    fig = Figure(figsize=(9.0, 6.4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    _draw_map(ax, snapshot, floor_plan)
    labels = _draw_frontiers_objects(ax, snapshot)
    labels += _draw_goals(ax, episode, records)
    _draw_reflections(ax, records, snapshot)
    labels += _draw_trajectory(ax, fig, points, starts)
    x0, x1, z0, z1 = _bounds(points, snapshot, episode, floor_plan)
    ax.set_xlim(x0, x1)
    ax.set_ylim(z1, z0)  # z grows downwards, like the map rows
    ax.set_aspect("equal")
    place_labels(ax, labels)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    results = ", ".join(
        f"{r.subtask_index + 1} {r.goal_type}: " + ("reached" if r.success else "missed" if r.success is not None else "not scored")
        for r in records
    )
    ax.set_title(f"{episode.scene_id} · episode {episode.episode_id}\nsubtasks: {results}", fontsize=9)
    _legend(ax)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    return path
