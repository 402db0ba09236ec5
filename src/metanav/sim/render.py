"""Ray-cast rendering of a house into RGB, metric z-depth and per-pixel instance ids.

Open3D's ``RaycastingScene`` (Embree) is built once per house and reused for every view. Rays are
generated in the OpenCV camera frame with direction ``((u - cx) / fx, (v - cy) / fy, 1)``: Open3D
reports the hit parameter in units of the direction's length, so the returned ``t_hit`` *is* the
z-depth the sensors deliver (not the ray length). Pixel centres sit at integer coordinates, matching
:meth:`metanav.types.CameraIntrinsics.from_hfov` (cx = (W − 1) / 2), so back-projecting a depth pixel
with the same intrinsics and ``T_world_cam`` lands on the mesh surface.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import open3d as o3d

from metanav.geometry import check_pose_matrix
from metanav.sim.house import House
from metanav.sim.meshes import KIND_CEILING, SceneMesh, build_scene_mesh
from metanav.types import CameraIntrinsics

_LIGHT = np.array([0.35, 0.85, 0.4]) / np.linalg.norm([0.35, 0.85, 0.4])  # a fixed "sun" for shape cues


def make_raycasting_scene(mesh: SceneMesh) -> o3d.t.geometry.RaycastingScene:
    scene = o3d.t.geometry.RaycastingScene()
    tmesh = o3d.t.geometry.TriangleMesh()
    tmesh.vertex.positions = o3d.core.Tensor(np.ascontiguousarray(mesh.vertices, dtype=np.float32))
    tmesh.triangle.indices = o3d.core.Tensor(np.ascontiguousarray(mesh.triangles, dtype=np.int32))
    scene.add_triangles(tmesh)
    return scene


@lru_cache(maxsize=16)
def _camera_directions(width: int, height: int, fx: float, fy: float, cx: float, cy: float) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame ray directions (H, W, 3) with z = 1, and their lengths (H, W); cached per camera."""
    u = (np.arange(width, dtype=np.float64) - cx) / fx
    v = (np.arange(height, dtype=np.float64) - cy) / fy
    dirs = np.empty((height, width, 3), dtype=np.float32)
    dirs[..., 0] = u[None, :]
    dirs[..., 1] = v[:, None]
    dirs[..., 2] = 1.0
    dirs.setflags(write=False)
    norms = np.linalg.norm(dirs, axis=-1)
    norms.setflags(write=False)
    return dirs, norms


def camera_rays(t_world_cam: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """(H, W, 6) rays [origin, direction] with camera-frame direction z = 1 (t_hit = z-depth)."""
    k = intrinsics
    dirs, _ = _camera_directions(k.width, k.height, k.fx, k.fy, k.cx, k.cy)
    rays = np.empty((k.height, k.width, 6), dtype=np.float32)
    rays[..., :3] = t_world_cam[:3, 3]
    rays[..., 3:] = dirs @ t_world_cam[:3, :3].T.astype(np.float32)
    return rays


class Renderer:
    """Renders views of one house. Build once per house; ``render`` is thread-safe for reads."""

    def __init__(self, house: House, mesh: SceneMesh | None = None) -> None:
        self.house = house
        self.mesh = mesh if mesh is not None else build_scene_mesh(house)
        self.scene = make_raycasting_scene(self.mesh)
        self._tri_rgb = self.mesh.color.astype(np.float32)
        self._overhead: tuple[o3d.t.geometry.RaycastingScene, np.ndarray] | None = None

    def cast(self, rays: np.ndarray) -> dict[str, np.ndarray]:
        out = self.scene.cast_rays(o3d.core.Tensor(np.ascontiguousarray(rays, dtype=np.float32)))
        return {k: out[k].numpy() for k in ("t_hit", "primitive_ids", "primitive_normals")}

    def render(
        self, t_world_cam: np.ndarray, intrinsics: CameraIntrinsics, max_depth_m: float = 10.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb uint8 HxWx3, depth float32 HxW z-depth in metres with 0 = no return or beyond
        ``max_depth_m``, instance ids int32 HxW with 0 = none / structure)."""
        t_world_cam = check_pose_matrix(t_world_cam)
        if not (max_depth_m > 0):
            raise ValueError(f"max_depth_m must be positive, got {max_depth_m}")
        rays = camera_rays(t_world_cam, intrinsics)
        hit = self.cast(rays)
        t = hit["t_hit"]
        valid = np.isfinite(t)
        prim = np.where(valid, hit["primitive_ids"], 0).astype(np.int64)
        depth = np.where(valid & (t <= max_depth_m), t, 0.0).astype(np.float32)
        instance = np.where(valid, self.mesh.instance[prim], 0).astype(np.int32)
        k = intrinsics
        _, norms = _camera_directions(k.width, k.height, k.fx, k.fy, k.cx, k.cy)
        rgb = self._shade(rays[..., 3:], norms, hit["primitive_normals"], prim, valid, t)
        return rgb, depth, instance

    def _shade(self, dirs: np.ndarray, norms: np.ndarray, normals: np.ndarray, prim: np.ndarray,
               valid: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Instance colour × (ambient + headlight + sun), dimmed slowly with distance."""
        head = np.abs(np.einsum("hwc,hwc->hw", normals, dirs)) / norms  # faces turned away look darker
        sun = np.abs(normals @ _LIGHT.astype(np.float32))
        dist = np.where(valid, t, 0.0) * norms
        light = (0.3 + 0.45 * head + 0.25 * sun) / (1.0 + 0.02 * dist)
        light[~valid] = 0.0
        rgb = self._tri_rgb[prim] * light[..., None]
        return np.clip(rgb, 0, 255).astype(np.uint8)

    def visible_fraction(self, eye: np.ndarray, points: np.ndarray, instance_id: int) -> float:
        """Share of ``points`` (on one object) seen unoccluded from ``eye``: the first hit along the
        ray toward each point must belong to the object."""
        points = np.asarray(points, dtype=np.float64)
        if len(points) == 0:
            return 0.0
        rays = np.concatenate([np.broadcast_to(eye, points.shape), points - eye], axis=1)
        hit = self.cast(rays.astype(np.float32))
        ok = np.isfinite(hit["t_hit"]) & (hit["t_hit"] <= 1.0 + 1e-3)
        inst = self.mesh.instance[np.where(ok, hit["primitive_ids"], 0).astype(np.int64)]
        return float(np.mean(ok & (inst == instance_id)))

    def top_down(self, resolution_m: float = 0.05) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
        """Orthographic view from just under the ceiling: (rgb HxWx3, instance ids, (x0, z0) of pixel 0).
        Row index grows with z, column with x."""
        lo, hi = self.house.bounds
        xs = np.arange(lo[0], hi[0], resolution_m) + resolution_m / 2
        zs = np.arange(lo[1], hi[1], resolution_m) + resolution_m / 2
        gx, gz = np.meshgrid(xs, zs)
        rays = np.zeros(gx.shape + (6,), dtype=np.float32)
        rays[..., 0], rays[..., 1], rays[..., 2] = gx, self.house.wall_height + 1.0, gz
        rays[..., 4] = -1.0
        if self._overhead is None:  # the ceiling would hide everything: a second scene without it
            keep = np.nonzero(self.mesh.kind != KIND_CEILING)[0]
            self._overhead = (make_raycasting_scene(self.mesh.select(keep)), keep)
        scene, keep = self._overhead
        out = scene.cast_rays(o3d.core.Tensor(rays))
        hit = {k: out[k].numpy() for k in ("t_hit", "primitive_ids", "primitive_normals")}
        valid = np.isfinite(hit["t_hit"])
        prim = keep[np.where(valid, hit["primitive_ids"], 0).astype(np.int64)]
        light = 0.6 + 0.4 * np.abs(hit["primitive_normals"] @ _LIGHT)
        rgb = self._tri_rgb[prim] * light[..., None]
        rgb[~valid] = 255.0
        inst = np.where(valid, self.mesh.instance[prim], 0)
        return np.clip(rgb, 0, 255).astype(np.uint8), inst.astype(np.int32), (float(lo[0]), float(lo[1]))
