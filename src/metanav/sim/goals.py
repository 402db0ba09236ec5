"""What makes an object a goal: view points around it, a description, image-goal cameras.

* **View points** (GOAT-Bench / HM3D-OVON ``view_points``): navigable points on a 0.25 m lattice within
  ``view_point_max_distance_m`` of the object's footprint from which a camera at sensor height sees
  the object unoccluded; ``iou`` is the share of sample points on the object that are visible.
* **Descriptions** (GOAT ``lang_desc``): attributes (size, colour, material), what it stands on or
  beside, its nearest neighbours and its room, so that "which one" can be told apart.
* **Image goals** (GOAT ``image_goals``): cameras a few object sizes away looking at the object, kept when the
  object fills a fair part of the frame and is mostly unoccluded (``frame_coverage``,
  ``object_coverage`` as in the real files).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from metanav.geometry import matrix_to_quat, quat_from_yaw, quat_to_matrix, yaw_towards
from metanav.sim.house import ObjectInstance
from metanav.sim.world import World
from metanav.types import CameraIntrinsics, ImageGoalCamera

_CV_FROM_HABITAT = np.diag([1.0, -1.0, -1.0])
MATERIAL_ADJECTIVE = {"wood": "wooden"}


@dataclass
class ViewPoint:
    position: np.ndarray  # on the floor (y = 0)
    rotation_wxyz: np.ndarray  # facing the object
    iou: float


def object_samples(world: World, obj: ObjectInstance, max_points: int = 48) -> np.ndarray:
    """Points on the object's surface (triangle centroids pulled 5% toward its centre)."""
    tris = world.mesh.triangles[world.mesh.instance == obj.instance_id]
    if len(tris) == 0:
        return np.zeros((0, 3))
    centroids = world.mesh.vertices[tris].mean(axis=1).astype(np.float64)
    center = obj.position
    pts = center + (centroids - center) * 0.95
    if len(pts) > max_points:
        pts = pts[np.linspace(0, len(pts) - 1, max_points).astype(int)]
    return pts


def _visible_fractions(world: World, eyes: np.ndarray, samples: np.ndarray, instance_id: int) -> np.ndarray:
    """(len(eyes),) share of samples whose first hit from each eye belongs to the instance."""
    n_e, n_s = len(eyes), len(samples)
    origins = np.repeat(eyes, n_s, axis=0)
    dirs = np.tile(samples, (n_e, 1)) - origins
    hit = world.renderer.cast(np.concatenate([origins, dirs], axis=1).astype(np.float32))
    ok = np.isfinite(hit["t_hit"]) & (hit["t_hit"] <= 1.0 + 1e-3)
    inst = world.mesh.instance[np.where(ok, hit["primitive_ids"], 0).astype(np.int64)]
    return (ok & (inst == instance_id)).reshape(n_e, n_s).mean(axis=1)


def view_points(world: World, obj: ObjectInstance, max_distance: float, spacing: float, eye_height: float,
                max_points: int, min_iou: float = 0.1) -> list[ViewPoint]:
    box = obj.aabb
    lo, hi = box.lo[[0, 2]], box.hi[[0, 2]]
    xs = np.arange(math.floor((lo[0] - max_distance) / spacing), math.ceil((hi[0] + max_distance) / spacing) + 1) * spacing
    zs = np.arange(math.floor((lo[1] - max_distance) / spacing), math.ceil((hi[1] + max_distance) / spacing) + 1) * spacing
    gx, gz = np.meshgrid(xs, zs)
    pts = np.stack([gx.ravel(), gz.ravel()], axis=1)
    gap = np.maximum(np.maximum(lo - pts, pts - hi), 0.0)
    dist = np.linalg.norm(gap, axis=1)
    keep = (dist <= max_distance) & (dist > 0)
    pts = pts[keep]
    nav = world.navmap.navigable_mask(np.stack([pts[:, 0], np.zeros(len(pts)), pts[:, 1]], axis=1))
    pts, dist = pts[nav], dist[keep][nav]
    samples = object_samples(world, obj)
    if len(pts) == 0 or len(samples) == 0:
        return []
    eyes = np.stack([pts[:, 0], np.full(len(pts), eye_height), pts[:, 1]], axis=1)
    frac = _visible_fractions(world, eyes, samples, obj.instance_id)
    order = sorted(range(len(pts)), key=lambda i: (-round(float(frac[i]), 3), float(dist[i]), float(pts[i, 0]), float(pts[i, 1])))
    out = []
    for i in order:
        if frac[i] < min_iou or len(out) >= max_points:
            break
        pos = np.array([pts[i, 0], 0.0, pts[i, 1]])
        out.append(ViewPoint(pos, quat_from_yaw(yaw_towards(pos, obj.position)), float(frac[i])))
    return out


# --------------------------------------------------------------------------------------------------
# descriptions
# --------------------------------------------------------------------------------------------------


def _phrase(obj: ObjectInstance) -> str:
    size = "" if obj.size_label == "medium" else f"{obj.size_label} "
    material = MATERIAL_ADJECTIVE.get(obj.material, obj.material)
    return f"{size}{obj.color} {material} {obj.category}"


def describe(world: World, obj: ObjectInstance, max_neighbours: int = 2, radius_m: float = 2.5) -> str:
    """GOAT-style ``lang_desc``: attributes, support / companion, nearest neighbours and room."""
    house = world.house
    text = f"the {_phrase(obj)}"
    parent = house.object_by_instance(obj.parent) if obj.parent is not None else None
    if parent is not None:
        rel = "on" if obj.placement == "surface" else "next to"
        text += f" {rel} the {parent.color} {parent.category}"
    skip = {obj.instance_id} | ({parent.instance_id} if parent is not None else set())
    skip |= {o.instance_id for o in house.objects if o.parent == obj.instance_id}
    others = [o for o in house.objects if o.room_id == obj.room_id and o.instance_id not in skip and o.category != obj.category]
    others.sort(key=lambda o: (float(np.linalg.norm(o.position - obj.position)), o.instance_id))
    near: list[str] = []
    for o in others:
        if float(np.linalg.norm(o.position - obj.position)) > radius_m or len(near) >= max_neighbours:
            break
        if o.category not in near:
            near.append(o.category)
    if near:
        names = [f"the {n}" for n in near]
        text += " near " + (names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1])
    text += f" in the {house.rooms[obj.room_id].room_type}"
    return text[0].upper() + text[1:] + "."


# --------------------------------------------------------------------------------------------------
# image goals
# --------------------------------------------------------------------------------------------------


def look_at_rotation(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(w, x, y, z) rotation of a Habitat camera (−z forward, y up) at ``eye`` looking at ``target``."""
    fwd = np.asarray(target, float) - np.asarray(eye, float)
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 1.0, 0.0])
    if np.linalg.norm(right) < 1e-6:
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    return matrix_to_quat(np.stack([right, up, -fwd], axis=1))


def goal_camera_pose(cam: ImageGoalCamera) -> np.ndarray:
    """4×4 ``T_world_cam`` (OpenCV axes) of an image-goal camera."""
    t = np.eye(4)
    t[:3, :3] = quat_to_matrix(cam.rotation) @ _CV_FROM_HABITAT
    t[:3, 3] = cam.position
    return t


def render_image_goal(world: World, cam: ImageGoalCamera, max_depth_m: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    """RGB and instance ids seen by an image-goal camera."""
    k = CameraIntrinsics.from_hfov(cam.width, cam.height, cam.hfov_deg)
    rgb, _, inst = world.renderer.render(goal_camera_pose(cam), k, max_depth_m)
    return rgb, inst


def image_goals(world: World, obj: ObjectInstance, rng: np.random.Generator, size: int,
                hfov_range: tuple[float, float], count: int = 3, min_frame: float = 0.01,
                max_frame: float = 0.6, min_object: float = 0.5) -> list[ImageGoalCamera]:
    """Cameras a few object sizes away (0.8–2 m for a cup, up to ~4 m for a bed: GOAT's image goals
    show the object in context), 1.0–1.6 m high, looking at it; kept when the object covers
    ``min_frame`` to ``max_frame`` of the picture and at least ``min_object`` of it is unoccluded."""
    samples = object_samples(world, obj)
    if len(samples) == 0:
        return []
    pts = world.navmap.navigable_points()
    extent = float(np.linalg.norm(obj.dims[[0, 2]])) / 2
    dist = np.linalg.norm(pts[:, [0, 2]] - obj.position[[0, 2]], axis=1)
    near, far = max(0.8, 2.0 * extent), max(2.0, 4.0 * extent)
    pts = pts[(dist >= near + extent) & (dist <= far + extent)]
    if len(pts) == 0:
        return []
    pts = pts[rng.permutation(len(pts))[:48]]
    eyes = pts + np.stack([np.zeros(len(pts)), rng.uniform(1.0, 1.6, len(pts)), np.zeros(len(pts))], axis=1)
    frac = _visible_fractions(world, eyes, samples, obj.instance_id)
    out: list[ImageGoalCamera] = []
    for i in np.argsort(-frac, kind="stable"):
        if len(out) >= count or frac[i] < min_object:
            break
        hfov = float(rng.uniform(*hfov_range))
        cam = ImageGoalCamera(eyes[i], look_at_rotation(eyes[i], obj.position), hfov, size, size)
        _, inst = render_image_goal(world, cam)
        frame_cov = float(np.mean(inst == obj.instance_id))
        if min_frame <= frame_cov <= max_frame:
            cam.frame_coverage, cam.object_coverage = frame_cov, float(frac[i])
            out.append(cam)
    return out


def distinct_descriptions(world: World, objs: list[ObjectInstance]) -> dict[int, tuple[str, bool]]:
    """Descriptions of the instances of one category, with more neighbours where two would read the
    same; instance id → (text, unique). Only unique ones make fair description goals."""
    texts = {o.instance_id: describe(world, o) for o in objs}
    for neighbours, radius in ((4, 3.5),):
        dup = [o for o in objs if list(texts.values()).count(texts[o.instance_id]) > 1]
        for o in dup:
            texts[o.instance_id] = describe(world, o, neighbours, radius)
    values = list(texts.values())
    return {iid: (t, values.count(t) == 1) for iid, t in texts.items()}
