"""Ray-cast rendering of a house into RGB, metric z-depth and per-pixel instance ids.

Open3D's ``RaycastingScene`` (Embree) is built once per house and reused for every view. Rays are
generated in the OpenCV camera frame with direction ``((u - cx) / fx, (v - cy) / fy, 1)``: Open3D
reports the hit parameter in units of the direction's length, so the returned ``t_hit`` *is* the
z-depth the sensors deliver (not the ray length). Pixel centres sit at integer coordinates, matching
:meth:`metanav.types.CameraIntrinsics.from_hfov` (cx = (W − 1) / 2), so back-projecting a depth pixel
with the same intrinsics and ``T_world_cam`` lands on the mesh surface.

Shading (``shading="textured"``, the default): each hit's colour is its surface's procedural
pattern (:mod:`metanav.sim.materials`) at the hit point in the surface's own frame, times the same
light as before (ambient + headlight + a fixed sun, dimmed slowly with distance), in one compiled
pass over the pixels. ``shading="flat"`` keeps the earlier flat per-triangle colours (the reference
``bench/bench_sim.py`` times against). Depth and instance ids never depend on the shading.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import open3d as o3d

from metanav.geometry import check_pose_matrix
from metanav.sim.house import House
from metanav.sim.materials import njit, pattern_value
from metanav.sim.meshes import KIND_CEILING, SceneMesh, build_scene_mesh
from metanav.types import CameraIntrinsics

SHADINGS = ("textured", "flat")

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

    def __init__(self, house: House, mesh: SceneMesh | None = None, shading: str = "textured") -> None:
        if shading not in SHADINGS:
            raise ValueError(f"unknown shading {shading!r}; choose one of: {', '.join(SHADINGS)}")
        self.shading = shading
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
        if self.shading == "flat":
            rgb = self._shade(rays[..., 3:], norms, hit["primitive_normals"], prim, valid, t)
        else:
            rgb = self._shade_textured(t_world_cam[:3, 3], rays[..., 3:], norms, hit["primitive_normals"], prim, valid, t)
        return rgb, depth, instance

    def _shade_textured(self, eye: np.ndarray, dirs: np.ndarray, norms: np.ndarray, normals: np.ndarray,
                        prim: np.ndarray, valid: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Procedural surface colour at each hit point × the light of :meth:`_shade`."""
        h, w = t.shape
        st = self.mesh.surfaces
        out = _shade_surfaces(
            np.asarray(eye, dtype=np.float32), dirs.reshape(-1, 3), norms.reshape(-1), normals.reshape(-1, 3),
            prim.reshape(-1), valid.reshape(-1), t.reshape(-1), self.mesh.surface, self._tri_rgb, st.pattern, st.tint,
            st.period, st.param, st.seed, st.frame, _LIGHT.astype(np.float32),
        )
        return out.reshape(h, w, 3)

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


@njit
def _shade_surfaces(eye, dirs, norms, normals, prim, valid, t, tri_surface, tri_rgb, pattern, tint, period, param,
                    seed, frame, light_dir):  # pragma: no cover - numba
    """Per pixel: hit point → surface frame → pattern mix of the triangle's colour and its tint →
    × light (see :meth:`Renderer._shade`).
    Serial on purpose (parallel numba kernels stall on the two shared cores, see mapping/tsdf.py)."""
    n = t.shape[0]
    out = np.zeros((n, 3), dtype=np.uint8)
    for i in range(n):
        if not valid[i]:
            continue
        tri = prim[i]
        s = tri_surface[tri]
        ti = t[i]
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        qx = eye[0] + ti * dx - frame[s, 0]
        qy = eye[1] + ti * dy - frame[s, 1]
        qz = eye[2] + ti * dz - frame[s, 2]
        c, sn = frame[s, 3], frame[s, 4]
        # world → surface frame: R_y(yaw)^T
        lx, lz = c * qx - sn * qz, sn * qx + c * qz
        lnx, lnz = c * nx - sn * nz, sn * nx + c * nz
        f, g = pattern_value(pattern[s], lx, qy, lz, lnx, ny, lnz, period[s], param[s], seed[s])
        head = abs(nx * dx + ny * dy + nz * dz) / norms[i]
        sun = abs(nx * light_dir[0] + ny * light_dir[1] + nz * light_dir[2])
        light = g * (0.3 + 0.45 * head + 0.25 * sun) / (1.0 + 0.02 * ti * norms[i])
        for k in range(3):
            v = tri_rgb[tri, k] * (1.0 + f * (tint[s, k] - 1.0)) * light
            out[i, k] = 255 if v >= 255.0 else (0 if v <= 0.0 else int(v))
    return out
