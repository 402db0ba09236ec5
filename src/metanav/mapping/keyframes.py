"""Keyframes: the agent's visual memory of what it has seen, as local features lifted to 3D.

An image goal is a photo taken from somewhere in the house. To say *where*, the agent needs the
appearance of the places it has seen tied to 3D: every keyframe keeps the ORB keypoints of one view
that have valid depth, as binary descriptors (32 bytes each) and world points (metres). Matching the
goal picture against these gives 2D–3D correspondences, from which the goal camera's pose follows
(``metanav.perception.goal_pose``) — the way visual relocalisation works on a robot.

A view becomes a keyframe only when no stored keyframe was taken from within ``min_distance_m`` and
``min_angle_deg`` of it, so standing still or turning back adds nothing. The memory belongs to the
episode (GOAT subtasks chain through one house) and is cleared with the map.

ORB was chosen over SIFT on development seed 1000 (83 image goals, 360 views from random navigable
points): the goal camera's pose was found for 65 goals with ORB against 33 with SIFT, at ~4 ms per
320² view against ~25 ms (``bench/bench_image_goal.py``).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from metanav.types import Observation


@dataclass
class KeyframeConfig:
    """How keyframes are chosen and how many features each keeps."""

    features: int = 800  # ORB keypoints per view (before those without depth are dropped)
    fast_threshold: int = 7  # ORB's FAST threshold: low, since rendered and indoor views are smooth
    min_points: int = 20  # a view with fewer keypoints on valid depth is not worth keeping
    min_distance_m: float = 0.5  # a new keyframe's camera is farther than this from every stored one…
    min_angle_deg: float = 30.0  # … or looks in a direction differing by more than this
    max_keyframes: int = 2000  # the oldest are dropped beyond this (~30 MB at 800 points each)
    max_depth_m: float = 10.0  # farther depth readings are too coarse to place a point


def orb_detector(config: KeyframeConfig) -> cv2.ORB:
    """The one detector keyframes and goal pictures share (descriptors must be comparable)."""
    return cv2.ORB_create(nfeatures=int(config.features), fastThreshold=int(config.fast_threshold))


def rgb_uint8(image: np.ndarray) -> np.ndarray:
    """An image as contiguous uint8 for OpenCV: uint8 as is, numbers in [0, 1] scaled by 255, others
    clipped to [0, 255] (NaN reads 0). Shared by keyframes and the goal-picture matcher."""
    img = np.asarray(image)
    if img.dtype == np.uint8:
        return np.ascontiguousarray(img)
    img = img.astype(np.float64)
    img = np.clip(img * 255.0 if np.nanmax(img) <= 1.0 else img, 0, 255)
    return np.nan_to_num(img).astype(np.uint8)


def grey_uint8(rgb: np.ndarray) -> np.ndarray:
    """An RGB image (uint8, or floats in [0, 1] / [0, 255]) as one uint8 grey channel."""
    return cv2.cvtColor(rgb_uint8(rgb), cv2.COLOR_RGB2GRAY)


@dataclass(frozen=True)
class Keyframe:
    """One view's features with their 3D positions."""

    step: int
    position: np.ndarray  # (3,) camera centre in the world, metres
    forward: np.ndarray  # (3,) unit viewing direction in the world
    descriptors: np.ndarray  # (N, 32) uint8 ORB descriptors
    points: np.ndarray  # (N, 3) float32 world points of the keypoints, metres


class KeyframeMemory:
    """The episode's keyframes (see the module docstring)."""

    def __init__(self, config: KeyframeConfig | None = None) -> None:
        self.config = config if config is not None else KeyframeConfig()
        self._detector = orb_detector(self.config)
        self._frames: list[Keyframe] = []

    def reset(self) -> None:
        """A new episode (a new house): forget every keyframe."""
        self._frames.clear()

    def __len__(self) -> int:
        return len(self._frames)

    def __iter__(self) -> Iterator[Keyframe]:
        return iter(list(self._frames))

    def _is_new(self, position: np.ndarray, forward: np.ndarray) -> bool:
        c = self.config
        cos_min = float(np.cos(np.radians(c.min_angle_deg)))
        for kf in reversed(self._frames):  # recent ones are the likeliest neighbours
            if float(np.linalg.norm(kf.position - position)) <= c.min_distance_m and float(kf.forward @ forward) >= cos_min:
                return False
        return True

    def add(self, obs: Observation) -> Keyframe | None:
        """Keep this view when it shows something new; returns the keyframe, or None."""
        pose = np.asarray(obs.camera_pose, dtype=np.float64)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            return None
        position, forward = pose[:3, 3].copy(), pose[:3, 2] / max(1e-9, float(np.linalg.norm(pose[:3, 2])))
        if not self._is_new(position, forward):
            return None
        kf = self._extract(obs, pose, position, forward)
        if kf is None:
            return None
        self._frames.append(kf)
        if len(self._frames) > int(self.config.max_keyframes):
            self._frames.pop(0)
        return kf

    def _extract(self, obs: Observation, pose: np.ndarray, position: np.ndarray, forward: np.ndarray) -> Keyframe | None:
        """ORB keypoints of the view that have valid depth (0, NaN, inf and far readings are skipped)."""
        depth = np.asarray(obs.depth, dtype=np.float32)
        if obs.rgb.ndim != 3 or depth.shape != obs.rgb.shape[:2]:
            return None
        keypoints, descriptors = self._detector.detectAndCompute(grey_uint8(obs.rgb), None)
        if descriptors is None or len(keypoints) < int(self.config.min_points):
            return None
        uv = np.array([k.pt for k in keypoints], dtype=np.float64).reshape(-1, 2)
        h, w = depth.shape
        u = np.clip(np.rint(uv[:, 0]).astype(int), 0, w - 1)
        v = np.clip(np.rint(uv[:, 1]).astype(int), 0, h - 1)
        z = depth[v, u].astype(np.float64)
        ok = np.isfinite(z) & (z > 0.05) & (z <= float(self.config.max_depth_m))
        if int(ok.sum()) < int(self.config.min_points):
            return None
        k = obs.intrinsics
        cam = np.stack([(uv[ok, 0] - k.cx) / k.fx * z[ok], (uv[ok, 1] - k.cy) / k.fy * z[ok], z[ok]], axis=1)
        world = cam @ pose[:3, :3].T + pose[:3, 3]
        return Keyframe(int(obs.step), position, forward, descriptors[ok].copy(), world.astype(np.float32))
