"""Where was the goal picture taken? The goal camera's pose from 2D–3D matches, then the object it shows.

GOAT-Bench gives an image goal as the picture and its camera intrinsics. The agent's keyframes
(``metanav.mapping.keyframes``) tie ORB features of what it has seen to 3D world points. For each
keyframe, the goal picture's ORB features are matched to the keyframe's (Lowe's ratio test) and the
goal camera's pose is solved with RANSAC PnP (OpenCV ``solvePnPRansac``, the known intrinsics, a
reprojection tolerance in pixels). A pose backed by at least ``min_inliers`` inliers is trusted; the
best one so far is kept. This is the visual relocalisation a robot would do, and it separates what
appearance cannot: two identical chairs of one dining set stand at different places.

The goal picture is taken looking at the goal object (GOAT's goal cameras face it), so the object
lies on the picture's central ray. The map object named is the one whose box (padded by
``box_padding_m``) the ray crosses within ``max_ray_m`` and whose centroid lies closest to the ray,
relative to the object's size (a vase on a table beats the table: the ray aims at the vase's centre).

On development seed 1000 (83 image goals, keyframes from 120 random navigable points × 3 views), a
pose was found for 65 goals, all within 0.4 m of the true camera, and the ray named the true instance
(ground-truth boxes) for all 65 (``bench/bench_image_goal.py`` prints the rates on any seeds).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from metanav.mapping.keyframes import Keyframe, KeyframeConfig, grey_uint8, orb_detector
from metanav.types import CameraIntrinsics, MapObject


@dataclass
class GoalPoseConfig:
    """Settings of the goal camera's relocalisation (pixels unless named otherwise)."""

    ratio: float = 0.75  # Lowe's ratio test on Hamming distances
    min_matches: int = 8  # fewer ratio-test matches with a keyframe: PnP is not tried
    min_inliers: int = 12  # a pose needs this many PnP inliers to be trusted
    reprojection_px: float = 4.0  # RANSAC inlier tolerance, in goal-picture pixels
    ransac_iterations: int = 200
    max_side_px: int = 640  # larger goal pictures are downscaled (intrinsics scaled with them)
    max_ray_m: float = 12.0  # the goal object is at most this far along the central ray
    box_padding_m: float = 0.1  # map boxes are padded by this before the ray test (boxes are partial)
    max_ray_offset: float = 1.0  # centroid-to-ray distance in half box diagonals above which nothing is named


@dataclass(frozen=True)
class GoalPose:
    """The goal camera as relocalised in the agent's world frame."""

    position: np.ndarray  # (3,) camera centre, metres
    direction: np.ndarray  # (3,) unit vector of the picture's central ray
    inliers: int  # PnP inliers behind this pose
    keyframe_step: int  # the step of the keyframe that gave it


@dataclass
class _GoalFeatures:
    keypoints: np.ndarray  # (N, 2) pixels of the (possibly downscaled) goal picture
    descriptors: np.ndarray  # (N, 32) uint8
    camera: np.ndarray  # (3, 3) intrinsic matrix at that scale


def _intrinsic_matrix(k: CameraIntrinsics, scale: float) -> np.ndarray:
    return np.array([[k.fx * scale, 0.0, k.cx * scale], [0.0, k.fy * scale, k.cy * scale], [0.0, 0.0, 1.0]])


class GoalPoseEstimator:
    """Relocalises one goal picture against keyframes; names the map object on its central ray."""

    def __init__(self, config: GoalPoseConfig | None = None, keyframes: KeyframeConfig | None = None) -> None:
        self.config = config if config is not None else GoalPoseConfig()
        self._detector = orb_detector(keyframes if keyframes is not None else KeyframeConfig())
        self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
        self._goal: _GoalFeatures | None = None
        self.best: GoalPose | None = None
        self._best_extrinsics: tuple[np.ndarray, np.ndarray] | None = None  # (rvec, tvec) of ``best``
        self._pool_world = np.zeros((0, 3))  # ratio-test matches of every keyframe tried so far …
        self._pool_image = np.zeros((0, 2))  # … (world point, goal-picture pixel), for the refinement

    def set_goal(self, image: np.ndarray | None, intrinsics: CameraIntrinsics | None) -> None:
        """Take a goal picture (already checked: H×W×3) and its camera; None forgets the goal."""
        self._goal, self.best, self._best_extrinsics = None, None, None
        self._pool_world, self._pool_image = np.zeros((0, 3)), np.zeros((0, 2))
        if image is None or intrinsics is None:
            return
        grey = grey_uint8(image)
        h, w = grey.shape
        scale = min(1.0, float(self.config.max_side_px) / max(h, w))
        if scale < 1.0:
            grey = cv2.resize(grey, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
        keypoints, descriptors = self._detector.detectAndCompute(grey, None)
        if descriptors is None or len(keypoints) < int(self.config.min_matches):
            return
        pts = np.array([k.pt for k in keypoints], dtype=np.float64).reshape(-1, 2)
        self._goal = _GoalFeatures(pts, descriptors, _intrinsic_matrix(intrinsics, scale))

    @property
    def has_goal(self) -> bool:
        return self._goal is not None

    def match(self, keyframes: Iterable[Keyframe]) -> GoalPose | None:
        """Try each keyframe; keep the best-supported trusted pose, refined with the matches of every
        keyframe that agree with it (views of one place from several steps). The best so far."""
        if self._goal is None:
            return self.best
        improved = False
        for kf in keyframes:
            found = self._pose_from(kf)
            if found is not None and (self.best is None or found[0].inliers > self.best.inliers):
                self.best, self._best_extrinsics = found
                improved = True
        if improved or (self.best is not None and len(self._pool_world) > self.best.inliers):
            self._refine()
        return self.best

    def _pose_from(self, kf: Keyframe) -> tuple[GoalPose, tuple[np.ndarray, np.ndarray]] | None:
        goal, c = self._goal, self.config
        assert goal is not None
        if len(kf.descriptors) < 2:
            return None
        pairs = self._matcher.knnMatch(goal.descriptors, kf.descriptors, k=2)
        good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < float(c.ratio) * p[1].distance]
        if len(good) < max(int(c.min_matches), 4):
            return None
        image_pts = goal.keypoints[[m.queryIdx for m in good]]
        world_pts = kf.points[[m.trainIdx for m in good]].astype(np.float64)
        self._pool(world_pts, image_pts)
        ok, rvec, tvec, inliers = cv2.solvePnPRansac(
            world_pts, image_pts, goal.camera, None, iterationsCount=int(c.ransac_iterations),
            reprojectionError=float(c.reprojection_px), confidence=0.99,
        )
        if not ok or inliers is None or len(inliers) < int(c.min_inliers):
            return None
        pose = self._pose(rvec, tvec, len(inliers), int(kf.step))
        return None if pose is None else (pose, (rvec, tvec))

    def _pool(self, world_pts: np.ndarray, image_pts: np.ndarray, limit: int = 20000) -> None:
        self._pool_world = np.concatenate([self._pool_world, world_pts])[-limit:]
        self._pool_image = np.concatenate([self._pool_image, image_pts])[-limit:]

    def _agreeing(self, rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
        """Mask of pooled matches that reproject within tolerance under (rvec, tvec), in front of the camera."""
        goal = self._goal
        assert goal is not None
        projected, _ = cv2.projectPoints(self._pool_world, rvec, tvec, goal.camera, None)
        error = np.linalg.norm(projected.reshape(-1, 2) - self._pool_image, axis=1)
        rotation, _ = cv2.Rodrigues(rvec)
        depth = (self._pool_world @ rotation.T + tvec.reshape(1, 3))[:, 2]
        return (error <= float(self.config.reprojection_px)) & (depth > 0)

    def _refine(self) -> None:
        """Least-squares pose on every pooled match that agrees with the best pose, while that adds support."""
        assert self.best is not None and self._best_extrinsics is not None and self._goal is not None
        rvec, tvec = (v.copy() for v in self._best_extrinsics)
        support = self.best.inliers
        for _ in range(3):
            keep = self._agreeing(rvec, tvec)
            if int(keep.sum()) <= support:
                break
            ok, r2, t2 = cv2.solvePnP(self._pool_world[keep], self._pool_image[keep], self._goal.camera, None,
                                      rvec.copy(), tvec.copy(), useExtrinsicGuess=True, flags=cv2.SOLVEPNP_ITERATIVE)
            if not ok:
                break
            support, rvec, tvec = int(keep.sum()), r2, t2
        if support > self.best.inliers:
            pose = self._pose(rvec, tvec, support, self.best.keyframe_step)
            if pose is not None:
                self.best, self._best_extrinsics = pose, (rvec, tvec)

    def _pose(self, rvec: np.ndarray, tvec: np.ndarray, inliers: int, step: int) -> GoalPose | None:
        goal = self._goal
        assert goal is not None
        rotation, _ = cv2.Rodrigues(rvec)
        centre = (-rotation.T @ tvec.reshape(3)).astype(np.float64)
        ray = rotation.T @ np.linalg.solve(goal.camera, np.array([goal.camera[0, 2], goal.camera[1, 2], 1.0]))
        if not (np.all(np.isfinite(centre)) and np.all(np.isfinite(ray))):
            return None
        return GoalPose(centre, ray / np.linalg.norm(ray), int(inliers), int(step))

    def object_on_ray(self, objects: Sequence[MapObject]) -> int | None:
        """The map object the goal picture shows (see the module docstring), None without a pose."""
        pose, c = self.best, self.config
        if pose is None:
            return None
        best_id, best_offset = None, float(c.max_ray_offset)
        for obj in objects:
            lo = np.minimum(obj.bbox_min, obj.bbox_max) - float(c.box_padding_m)
            hi = np.maximum(obj.bbox_min, obj.bbox_max) + float(c.box_padding_m)
            if not _ray_hits_box(pose.position, pose.direction, lo, hi, float(c.max_ray_m)):
                continue
            rel = np.asarray(obj.centroid, dtype=np.float64) - pose.position
            offset = float(np.linalg.norm(rel - (rel @ pose.direction) * pose.direction))
            offset /= max(0.1, 0.5 * float(np.linalg.norm(hi - lo)))
            if offset <= best_offset:
                best_id, best_offset = int(obj.object_id), offset
        return best_id


def _ray_hits_box(origin: np.ndarray, direction: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_t: float) -> bool:
    """Slab test: does origin + t·direction (0 ≤ t ≤ max_t) cross the axis-aligned box [lo, hi]?"""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - origin) / direction, (hi - origin) / direction
    near = np.where(np.isnan(t1), -np.inf, np.minimum(t1, t2))
    far = np.where(np.isnan(t2), np.inf, np.maximum(t1, t2))
    t_near, t_far = float(near.max()), float(far.min())
    return t_far >= max(t_near, 0.0) and t_near <= max_t
