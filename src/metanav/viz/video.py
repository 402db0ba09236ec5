"""Animated GIF of an episode: the egocentric view beside the growing top-down map, one frame a step.

Frames are rasterised and written with Pillow (a few ms each, unlike matplotlib), from the same data as the
static map: the agent's occupancy grid and frontiers at that step, the trajectory so far and the
goals. The recorder is the runner's step observer, so it costs nothing when videos are off.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from PIL import Image, ImageDraw

from metanav.viz.topdown import FloorPlan, occupancy_rgba, plan_rgb

PANEL = 256  # pixels per panel side
MAX_FRAMES = 150


class EpisodeRecorder:
    """Collects per-step views and map states; :meth:`write` renders them into a GIF."""

    def __init__(self, goal_points_by_subtask: Sequence[Sequence[np.ndarray]] = ()) -> None:
        self.goals = [np.asarray(g, dtype=np.float64).reshape(-1, 3) for g in goal_points_by_subtask]
        self.frames: list[dict[str, Any]] = []
        self._reflections = 0
        self._reflected_at: list[np.ndarray] = []

    def on_step(self, subtask_index: int, observations: list[Any], agent: Any, trajectory: list[np.ndarray]) -> None:
        view = next((o for o in observations if o.view_index == 0), observations[0] if observations else None)
        rgb = None if view is None else _thumb(view.rgb)
        snap = agent.snapshot()
        fired = len(agent.report().reflections)
        if fired > self._reflections:  # reflection fired at this step (paper §3.4)
            self._reflected_at.append(np.asarray(trajectory[-1], dtype=np.float64).copy())
        self._reflections = fired
        occ = None if snap.occupancy is None else np.array(snap.occupancy, dtype=np.int8, copy=True)
        self.frames.append({
            "subtask": subtask_index,
            "rgb": rgb,
            "occupancy": occ,
            "origin": tuple(snap.origin_xz),
            "res": float(snap.resolution_m),
            "frontiers": [(float(f.centroid[0]), float(f.centroid[2])) for f in snap.frontiers],
            "position": np.asarray(trajectory[-1], dtype=np.float64).copy(),
            "reflections": len(self._reflected_at),
        })

    def _bounds(self, floor_plan: FloorPlan | None) -> tuple[float, float, float, float]:
        xs: list[float] = []
        zs: list[float] = []
        for fr in self.frames:
            xs.append(fr["position"][0])
            zs.append(fr["position"][2])
            if fr["occupancy"] is not None:
                h, w = fr["occupancy"].shape
                xs += [fr["origin"][0], fr["origin"][0] + w * fr["res"]]
                zs += [fr["origin"][1], fr["origin"][1] + h * fr["res"]]
        for g in self.goals:
            xs += list(g[:, 0])
            zs += list(g[:, 2])
        if floor_plan is not None:
            img, origin, res = floor_plan
            h, w = np.asarray(img).shape[:2]
            xs += [origin[0], origin[0] + w * res]
            zs += [origin[1], origin[1] + h * res]
        pad = 0.5
        x0, x1, z0, z1 = min(xs) - pad, max(xs) + pad, min(zs) - pad, max(zs) + pad
        side = max(x1 - x0, z1 - z0)
        return x0, z0, side, side

    def write(self, path: Path, floor_plan: FloorPlan | None = None, fps: float = 4.0) -> Path | None:
        """Render and save the GIF; returns None when nothing was recorded."""
        if not self.frames:
            return None
        bounds = self._bounds(floor_plan)
        background = _background(floor_plan, bounds)
        picks = np.linspace(0, len(self.frames) - 1, min(len(self.frames), MAX_FRAMES)).round().astype(int)
        cmap = colormaps["viridis"]
        images = []
        for k in picks:
            topdown = self._map_frame(int(k), background, bounds, cmap)
            ego = self.frames[k]["rgb"]
            ego = np.zeros((PANEL, PANEL, 3), np.uint8) if ego is None else ego
            images.append(np.concatenate([ego, topdown], axis=1))
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        # Fast-octree quantisation per frame: Pillow's default median cut takes ~0.25 s a frame.
        frames = [Image.fromarray(im).quantize(colors=255, method=Image.Quantize.FASTOCTREE) for im in images]
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0, optimize=False)
        return path

    def _map_frame(self, k: int, background: np.ndarray, bounds: tuple[float, float, float, float], cmap: Any) -> np.ndarray:
        x0, z0, side, _ = bounds
        scale = PANEL / side

        def px(x: float, z: float) -> tuple[float, float]:
            return ((x - x0) * scale, (z - z0) * scale)

        fr = self.frames[k]
        canvas = background.copy()
        if fr["occupancy"] is not None:
            canvas = _blend_grid(canvas, occupancy_rgba(fr["occupancy"], True), fr["origin"], fr["res"], bounds)
        img = Image.fromarray(canvas)
        draw = ImageDraw.Draw(img)
        for j, g in enumerate(self.goals):  # the current subtask's goal red, the others pale
            colour = (214, 39, 40) if j == fr["subtask"] else (240, 180, 180)
            for p in g:
                cx, cy = px(p[0], p[2])
                draw.ellipse([cx - 3, cy - 3, cx + 3, cy + 3], fill=colour)
        for x, z in fr["frontiers"]:
            cx, cy = px(x, z)
            draw.line([cx - 4, cy, cx + 4, cy], fill=(255, 127, 14), width=2)
            draw.line([cx, cy - 4, cx, cy + 4], fill=(255, 127, 14), width=2)
        pts = [self.frames[j]["position"] for j in range(k + 1)]
        for j in range(1, len(pts)):
            c = tuple(int(255 * v) for v in cmap(j / max(len(self.frames), 2))[:3])
            draw.line([px(pts[j - 1][0], pts[j - 1][2]), px(pts[j][0], pts[j][2])], fill=c, width=3)
        for p in self._reflected_at[: fr["reflections"]]:
            cx, cy = px(p[0], p[2])
            draw.polygon([(cx, cy - 6), (cx - 5, cy + 4), (cx + 5, cy + 4)], fill=(227, 119, 194), outline=(0, 0, 0))
        cx, cy = px(pts[-1][0], pts[-1][2])
        draw.ellipse([cx - 5, cy - 5, cx + 5, cy + 5], fill=(255, 191, 0), outline=(0, 0, 0))
        draw.text((4, 4), f"step {k + 1}  subtask {fr['subtask'] + 1}", fill=(0, 0, 0))
        return np.asarray(img)


def _thumb(rgb: np.ndarray) -> np.ndarray:
    img = Image.fromarray(np.asarray(rgb, dtype=np.uint8)).resize((PANEL, PANEL), Image.BILINEAR)
    return np.asarray(img)


def _world_grid(bounds: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    x0, z0, side, _ = bounds
    centers = (np.arange(PANEL) + 0.5) * side / PANEL
    return np.meshgrid(x0 + centers, z0 + centers)  # (PANEL, PANEL) world x and z per pixel


def _sample(grid: np.ndarray, origin: Sequence[float], res: float, bounds: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Nearest-neighbour lookup of a map grid at every pixel: (values, inside mask)."""
    wx, wz = _world_grid(bounds)
    col = np.floor((wx - origin[0]) / res).astype(int)
    row = np.floor((wz - origin[1]) / res).astype(int)
    h, w = grid.shape[:2]
    inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
    vals = grid[np.clip(row, 0, h - 1), np.clip(col, 0, w - 1)]
    return vals, inside


def _background(floor_plan: FloorPlan | None, bounds: tuple[float, float, float, float]) -> np.ndarray:
    canvas = np.full((PANEL, PANEL, 3), 217, dtype=np.uint8)
    if floor_plan is None:
        return canvas
    img, origin, res = floor_plan
    rgb = plan_rgb(img)
    vals, inside = _sample(rgb, origin, res, bounds)
    canvas[inside] = (vals[inside] * 255).astype(np.uint8)
    return canvas


def _blend_grid(canvas: np.ndarray, rgba: np.ndarray, origin: Sequence[float], res: float, bounds: tuple[float, float, float, float]) -> np.ndarray:
    vals, inside = _sample(rgba, origin, res, bounds)
    alpha = (vals[..., 3] * inside)[..., None]
    out = canvas.astype(np.float32) * (1 - alpha) + vals[..., :3] * 255.0 * alpha
    return out.clip(0, 255).astype(np.uint8)
