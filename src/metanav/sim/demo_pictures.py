"""Pictures of one generated house: a labelled top-down map and what the robot's camera sees.

``write_scene_pictures`` is what ``metanav demo`` shows before (and besides) an agent run: the map
(overhead render, rooms labelled, navigable area, doors, objects, one sample shortest path) and the
RGB / depth / instance images of a few views taken with the configured sensor.
"""

from __future__ import annotations

import math
from pathlib import Path

import imageio.v3 as iio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from metanav.envs.config import check_sensor
from metanav.geometry import camera_to_world, quat_from_yaw, yaw_towards
from metanav.sim.world import World, world_for_config

MAP_RESOLUTION_M = 0.03


def instance_colors(instance_ids: np.ndarray) -> np.ndarray:
    """A stable random colour per instance id (0 = black), for instance-id images."""
    ids = instance_ids.astype(np.int64)
    rgb = np.stack([(ids * 97) % 223, (ids * 57 + 80) % 211, (ids * 151 + 40) % 199], axis=-1) + 32
    rgb[ids == 0] = 0
    return rgb.astype(np.uint8)


def depth_image(depth: np.ndarray, max_depth: float) -> np.ndarray:
    cmap = plt.get_cmap("viridis")
    img = (cmap(np.clip(depth / max_depth, 0, 1))[..., :3] * 255).astype(np.uint8)
    img[depth <= 0] = 0
    return img


def _sample_path(world: World) -> tuple[list[np.ndarray], str]:
    """The shortest path between the two rooms farthest apart (geodesically) — shows detours."""
    nav = world.navmap
    rooms = [r for r in world.house.rooms if not r.is_corridor] or world.house.rooms
    centers = [nav.snap(r.center) for r in rooms]
    field = nav.distance_field([centers[0]])
    dists = [field[nav.to_cell(c)] for c in centers]
    far = int(np.argmax([d if math.isfinite(d) else -1 for d in dists]))
    field = nav.distance_field([centers[far]])
    dists = [field[nav.to_cell(c)] for c in centers]
    other = int(np.argmax([d if math.isfinite(d) else -1 for d in dists]))
    path = nav.shortest_path(centers[far], centers[other]) or [centers[far]]
    return path, f"{rooms[far].name} → {rooms[other].name}"


def top_down_map(world: World, path_to: Path) -> Path:
    house, nav = world.house, world.navmap
    rgb, _, (x0, z0) = world.renderer.top_down(MAP_RESOLUTION_M)
    extent = (x0, x0 + rgb.shape[1] * MAP_RESOLUTION_M, z0 + rgb.shape[0] * MAP_RESOLUTION_M, z0)
    fig, ax = plt.subplots(figsize=(10, 10 * rgb.shape[0] / max(rgb.shape[1], 1) + 0.6), dpi=110)
    ax.imshow(rgb, extent=extent)
    nav_rgba = np.zeros(nav.shape + (4,))
    nav_rgba[nav.navigable] = (0.1, 0.8, 0.2, 0.28)
    ax.imshow(nav_rgba, extent=(nav.origin[0], nav.origin[0] + nav.shape[1] * nav.resolution,
                                nav.origin[1] + nav.shape[0] * nav.resolution, nav.origin[1]))
    for room in house.rooms:
        c = room.center
        ax.text(c[0], c[2], room.name, ha="center", va="center", fontsize=8, weight="bold",
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "alpha": 0.75, "lw": 0})
    for door in house.doors:
        p = door.position
        ax.plot(p[0], p[2], marker="s", ms=4, color="orange" if door.narrow else "saddlebrown")
    for obj in house.objects:
        if obj.placement in ("free", "wall"):
            p = obj.position
            ax.text(p[0], p[2], obj.category, fontsize=4.5, ha="center", va="center", color="black", alpha=0.85)
    path, label = _sample_path(world)
    pts = np.asarray(path)
    ax.plot(pts[:, 0], pts[:, 2], "-", color="red", lw=2.2)
    ax.plot(pts[0, 0], pts[0, 2], "o", color="red", ms=7)
    ax.plot(pts[-1, 0], pts[-1, 2], "*", color="red", ms=12)
    ax.set_title(
        f"{house.scene_id}: {len([r for r in house.rooms if not r.is_corridor])} rooms, {house.area_m2:.0f} m², "
        f"{len(house.objects)} objects, {len({o.category for o in house.objects})} categories\n"
        f"green = navigable at radius {nav.agent_radius:.2f} m; squares = doors (orange = narrow); "
        f"red = shortest path {label}, {nav.path_length(path):.1f} m",
        fontsize=9,
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    fig.tight_layout()
    fig.savefig(path_to)
    plt.close(fig)
    return path_to


def _view_poses(world: World, count: int) -> list[tuple[str, np.ndarray, float]]:
    """Views from the doorway side of a few rooms, looking at the room's largest object."""
    house = world.house
    rooms = sorted((r for r in house.rooms if not r.is_corridor), key=lambda r: -r.area_m2)[:count]
    poses = []
    for room in rooms:
        objs = [o for o in house.objects if o.room_id == room.room_id and o.placement in ("wall", "free")]
        pos = world.navmap.snap(room.center)
        if objs:
            big = max(objs, key=lambda o: float(np.prod(o.dims)))
            yaw = yaw_towards(pos, big.position)
        else:
            yaw = 0.0
        poses.append((room.name, pos, yaw))
    return poses


def write_scene_pictures(out_dir: str | Path, seed: int, config) -> list[Path]:  # config: MetaNavConfig
    """Top-down map plus RGB / depth / instance images of a few views; returns the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    world = world_for_config(int(seed), config)
    k = check_sensor(config.sensor)
    files = [top_down_map(world, out / "topdown_map.png")]
    views = _view_poses(world, 3)
    fig, axes = plt.subplots(len(views), 3, figsize=(9, 3 * len(views)), dpi=110, squeeze=False)
    max_depth = float(config.sensor.max_depth_m)
    for i, (name, pos, yaw) in enumerate(views):
        t_wc = camera_to_world(pos, quat_from_yaw(yaw), float(config.sensor.height_m), float(config.sensor.tilt_deg))
        rgb, depth, inst = world.renderer.render(t_wc, k, max_depth)
        shown = float(depth.max()) if depth.max() > 0 else max_depth
        images = {"rgb": rgb, "depth": depth_image(depth, shown), "instances": instance_colors(inst)}
        for j, (kind, img) in enumerate(images.items()):
            path = out / f"view{i}_{kind}.png"
            iio.imwrite(path, img)
            files.append(path)
            axes[i, j].imshow(img)
            axes[i, j].set_axis_off()
            label = f"{name}: {kind}" + (f" (0–{shown:.1f} m)" if kind == "depth" else "")
            axes[i, j].set_title(label, fontsize=8)
    fig.suptitle(f"{world.house.scene_id}, camera {k.width}×{k.height}, HFOV {k.hfov_deg:.0f}°, "
                 f"{config.sensor.height_m} m high, tilt {config.sensor.tilt_deg}°", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "views.png")
    plt.close(fig)
    files.append(out / "views.png")
    return files
