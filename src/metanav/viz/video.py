"""Animated GIF of an episode: the egocentric view beside the growing top-down map, one frame a step,
under a banner with the subtask's instruction; and the same frames as small JPEGs for the run page.

Frames are rasterised and written with Pillow (a few ms each, unlike matplotlib), from the same data as the
static map: the agent's occupancy grid and frontiers at that step, the trajectory so far and the
goals. The recorder is the runner's step observer, so it costs nothing when videos are off.
``eval.videos`` takes a number of episodes or ``all`` (:func:`video_wanted`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from PIL import Image, ImageDraw, ImageFont

from metanav.viz import files
from metanav.viz.topdown import FloorPlan, finite_points, occupancy_rgba, plan_rgb

PANEL = 320  # pixels per panel side: the map's labels and the view stay readable at 100 %
MAX_FRAMES = 150
BANNER = 58  # pixels of instruction text above the panels (two lines and the step counter)
LEGEND = 22  # pixels of legend in words below the panels
FRAME_JPEG_QUALITY = 70  # per-step frames of the run page: ~20 KB each at 2 × PANEL


def video_wanted(setting: object, index: int) -> bool:
    """Whether episode ``index`` (0-based) gets a video under ``eval.videos``: a count N (the first N
    episodes), ``all`` (or -1: every episode) or 0 (none). Raises ``ValueError`` naming a bad value."""
    limit = video_limit(setting)
    return limit < 0 or index < limit


def video_limit(setting: object) -> int:
    """``eval.videos`` as a number of episodes, -1 for all; ``ValueError`` in plain words otherwise."""
    text = str(setting).strip().lower()
    if text in ("all", "-1"):
        return -1
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"eval.videos must be a number of episodes or 'all', got {setting!r}") from None
    if value < 0:
        raise ValueError(f"eval.videos must be a number of episodes (0 or more) or 'all', got {setting!r}")
    return value


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """DejaVu Sans from matplotlib's own fonts (always installed with it), else Pillow's default."""
    from matplotlib import font_manager

    try:
        return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)
    except OSError:
        return ImageFont.load_default(size)


class EpisodeRecorder:
    """Collects per-step views and map states; :meth:`write` renders them into a GIF."""

    def __init__(self, goal_points_by_subtask: Sequence[Sequence[np.ndarray]] = ()) -> None:
        self.goals = [finite_points(g) for g in goal_points_by_subtask]
        self.frames: list[dict[str, Any]] = []
        self._reflections = 0
        self._reflected_at: list[np.ndarray] = []
        self._render_key: int | None = None  # the floor plan the kept panels were drawn over
        self._rendered: dict[int, np.ndarray] = {}
        self._render_ctx: tuple[Any, ...] = ()

    def on_step(self, subtask_index: int, observations: list[Any], agent: Any, trajectory: list[np.ndarray]) -> None:
        view = next((o for o in observations if o.view_index == 0), observations[0] if observations else None)
        rgb = None if view is None else _thumb(view.rgb)
        snap = agent.snapshot()
        fired = len(agent.report().reflections)
        here = np.asarray(trajectory[-1], dtype=np.float64).copy() if len(trajectory) else np.full(3, np.nan)
        if fired > self._reflections:  # reflection fired at this step (paper §3.4)
            self._reflected_at.append(here)
        self._reflections = fired
        occ = None if snap.occupancy is None else np.array(snap.occupancy, dtype=np.int8, copy=True)
        self.frames.append({
            "subtask": subtask_index,
            "rgb": rgb,
            "occupancy": occ,
            "origin": tuple(snap.origin_xz),
            "res": float(snap.resolution_m),
            "frontiers": [(float(f.centroid[0]), float(f.centroid[2])) for f in snap.frontiers],
            "position": here,
            "reflections": len(self._reflected_at),
        })

    def _bounds(self, floor_plan: FloorPlan | None) -> tuple[float, float, float, float]:
        xs: list[float] = []
        zs: list[float] = []
        for fr in self.frames:
            if np.all(np.isfinite(fr["position"])):
                xs.append(fr["position"][0])
                zs.append(fr["position"][2])
            if fr["occupancy"] is not None:
                h, w = fr["occupancy"].shape
                corners = [fr["origin"][0], fr["origin"][0] + w * fr["res"], fr["origin"][1], fr["origin"][1] + h * fr["res"]]
                if np.all(np.isfinite(corners)):
                    xs += corners[:2]
                    zs += corners[2:]
        for g in self.goals:
            xs += list(g[:, 0])
            zs += list(g[:, 2])
        if floor_plan is not None:
            img, origin, res = floor_plan
            h, w = np.asarray(img).shape[:2]
            corners = [origin[0], origin[0] + w * res, origin[1], origin[1] + h * res]
            if np.all(np.isfinite(corners)):
                xs += corners[:2]
                zs += corners[2:]
        if not xs:  # nothing placeable (every position NaN): an empty 2 m square
            xs, zs = [-1.0, 1.0], [-1.0, 1.0]
        pad = 0.5
        x0, x1, z0, z1 = min(xs) - pad, max(xs) + pad, min(zs) - pad, max(zs) + pad
        side = max(x1 - x0, z1 - z0)
        return x0, z0, side, side

    def _panel(self, k: int, floor_plan: FloorPlan | None, keep: bool = False) -> np.ndarray:
        """View | map of frame ``k``; ``keep`` holds it for a later call (the GIF's frames, at most
        :data:`MAX_FRAMES`, are reused for the page's frames instead of drawn twice)."""
        key = id(floor_plan)
        if self._render_key != key:
            bounds = self._bounds(floor_plan)
            self._render_key, self._rendered = key, {}
            self._render_ctx = (_background(floor_plan, bounds), bounds, colormaps["viridis"])
        if k in self._rendered:
            return self._rendered[k]
        background, bounds, cmap = self._render_ctx
        ego = self.frames[k]["rgb"]
        ego = np.zeros((PANEL, PANEL, 3), np.uint8) if ego is None else ego
        panel = np.concatenate([ego, self._map_frame(k, background, bounds, cmap)], axis=1)
        if keep:
            self._rendered[k] = panel
        return panel

    def _panels(self, floor_plan: FloorPlan | None) -> list[tuple[int, np.ndarray]]:
        """(frame index, view | map image) for at most :data:`MAX_FRAMES` evenly picked steps."""
        picks = np.linspace(0, len(self.frames) - 1, min(len(self.frames), MAX_FRAMES)).round().astype(int)
        return [(k, self._panel(k, floor_plan, keep=True)) for k in dict.fromkeys(int(p) for p in picks)]

    def write(
        self, path: Path, floor_plan: FloorPlan | None = None, fps: float = 4.0, instructions: Sequence[str] = ()
    ) -> Path | None:
        """Render and save the GIF (``instructions``: the text of each subtask, shown above the
        panels); returns None when nothing was recorded."""
        if not self.frames:
            return None
        images = [self._with_banner(k, im, instructions) for k, im in self._panels(floor_plan)]
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        # Fast-octree quantisation per frame: Pillow's default median cut takes ~0.25 s a frame.
        frames = [Image.fromarray(im).quantize(colors=255, method=Image.Quantize.FASTOCTREE) for im in images]
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0, optimize=False)
        return path

    def write_frames(self, folder: Path, floor_plan: FloorPlan | None = None) -> list[Path]:
        """Every recorded step as a JPEG (view | map) named by :func:`metanav.viz.files.frame_name`
        (subtask, step within the subtask), for the run page's step slider."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        written = []
        local: dict[int, int] = {}
        for k, fr in enumerate(self.frames):
            step = local.get(fr["subtask"], 0)
            local[fr["subtask"]] = step + 1
            image = self._panel(k, floor_plan)
            target = folder / files.frame_name(fr["subtask"], step)
            Image.fromarray(image).save(target, quality=FRAME_JPEG_QUALITY)
            written.append(target)
        return written

    def release(self) -> None:
        """Drop the kept panels (up to :data:`MAX_FRAMES` images) once the files are written."""
        self._rendered, self._render_key = {}, None

    def _with_banner(self, k: int, panels: np.ndarray, instructions: Sequence[str]) -> np.ndarray:
        """The instruction (wrapped, two lines at most) and step above, the legend in words below."""
        fr = self.frames[k]
        h, w = panels.shape[:2]
        img = Image.new("RGB", (w, h + BANNER + LEGEND), (255, 255, 255))
        img.paste(Image.fromarray(panels), (0, BANNER))
        draw = ImageDraw.Draw(img)
        big, small = _font(15), _font(12)
        i = int(fr["subtask"])
        text = instructions[i] if i < len(instructions) else ""
        total = max(f["subtask"] for f in self.frames) + 1
        head = f"Subtask {i + 1}/{total} · step {self._local_step(k) + 1}"
        draw.text((6, 3), head, fill=(60, 60, 60), font=small)
        for row, line in enumerate(_wrap(text or "(no instruction recorded)", big, w - 12)[:2]):
            draw.text((6, 18 + 19 * row), line, fill=(0, 0, 0), font=big)
        legend = "yellow dot: agent · coloured line: path · orange +: frontiers · red dots: goal · pink ▲: reflection"
        draw.text((6, h + BANNER + 4), legend, fill=(40, 40, 40), font=small)
        return np.asarray(img)

    def _local_step(self, k: int) -> int:
        sub = self.frames[k]["subtask"]
        return sum(1 for f in self.frames[:k] if f["subtask"] == sub)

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
            if not np.isfinite([x, z]).all():
                continue
            cx, cy = px(x, z)
            draw.line([cx - 4, cy, cx + 4, cy], fill=(255, 127, 14), width=2)
            draw.line([cx, cy - 4, cx, cy + 4], fill=(255, 127, 14), width=2)
        pts = [self.frames[j]["position"] for j in range(k + 1)]
        for j in range(1, len(pts)):
            if not (np.isfinite(pts[j - 1]).all() and np.isfinite(pts[j]).all()):
                continue
            c = tuple(int(255 * v) for v in cmap(j / max(len(self.frames), 2))[:3])
            draw.line([px(pts[j - 1][0], pts[j - 1][2]), px(pts[j][0], pts[j][2])], fill=c, width=3)
        for p in self._reflected_at[: fr["reflections"]]:
            if not np.isfinite(p).all():
                continue
            cx, cy = px(p[0], p[2])
            draw.polygon([(cx, cy - 6), (cx - 5, cy + 4), (cx + 5, cy + 4)], fill=(227, 119, 194), outline=(0, 0, 0))
        if np.isfinite(pts[-1]).all():
            cx, cy = px(pts[-1][0], pts[-1][2])
            draw.ellipse([cx - 5, cy - 5, cx + 5, cy + 5], fill=(255, 191, 0), outline=(0, 0, 0))
        return np.asarray(img)


def _wrap(text: str, font: Any, width: int) -> list[str]:
    """Greedy word wrap of ``text`` to lines at most ``width`` pixels wide in ``font``."""
    lines: list[str] = []
    line = ""
    for word in text.split():
        trial = f"{line} {word}".strip()
        if font.getlength(trial) <= width or not line:
            line = trial
        else:
            lines.append(line)
            line = word
    if line:
        lines.append(line)
    if len(lines) > 2:
        lines = [lines[0], lines[1][: max(len(lines[1]) - 1, 0)] + "…"]
    return lines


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


def write_episode_video(
    folder: Path, stem: str, recorder: EpisodeRecorder, instructions: Sequence[str], floor_plan: FloorPlan | None
) -> None:
    """The episode's GIF (with its instructions) and its per-step frames, under their shared names."""
    folder = Path(folder)
    recorder.write(folder / files.video_name(stem), floor_plan=floor_plan, instructions=instructions)
    recorder.write_frames(folder / files.frames_dir_name(stem), floor_plan=floor_plan)
    recorder.release()


def write_goal_images(folder: Path, stem: str, env: Any, episode: Any) -> list[Path]:
    """The picture of every image goal of ``episode`` (what the agent was given), as JPEG.

    ``env.instruction(i)`` is what the runner handed the agent; it is asked again here, after the
    episode, so the run page can show the goal picture beside the subtask.
    """
    written = []
    for i, subtask in enumerate(episode.subtasks):
        if getattr(subtask.goal_type, "value", subtask.goal_type) != "image":
            continue
        image = getattr(env.instruction(i), "image", None)
        if image is None:
            continue
        target = Path(folder) / files.goal_image_name(stem, i)
        Image.fromarray(np.asarray(image, dtype=np.uint8)).save(target, quality=85)
        written.append(target)
    return written
