"""Coordinate conventions and the small amount of rigid-body math every module shares.

World frame (Habitat's): metres, **y up**, the floor is the x–z plane. An agent with yaw ``θ`` faces
``(-sin θ, 0, -cos θ)``; yaw grows counter-clockwise seen from above (a left turn). 2D "floor"
coordinates are ``(x, z)``.

Camera frame (OpenCV's): x right, y down, z forward. ``T_world_cam`` maps camera points to the world.
Quaternions are stored ``(w, x, y, z)``; the loaders convert the benchmarks' other orders once.
"""

from __future__ import annotations

import math

import numpy as np

# Rotation from the OpenCV camera axes to Habitat's agent axes (x right, y up, -z forward).
_CV_TO_AGENT = np.diag([1.0, -1.0, -1.0])


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z); raises on zero or non-finite input."""
    q = np.asarray(q, dtype=np.float64).reshape(4)
    norm = float(np.linalg.norm(q))
    if not np.isfinite(q).all() or norm < 1e-12:
        raise ValueError(f"invalid quaternion {q.tolist()}: must be finite and non-zero")
    return q / norm


def quat_from_yaw(yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` radians about +y."""
    return np.array([math.cos(yaw / 2.0), 0.0, math.sin(yaw / 2.0), 0.0])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """3×3 rotation matrix of a (w, x, y, z) quaternion."""
    w, x, y, z = quat_normalize(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """(w, x, y, z) quaternion of a 3×3 rotation matrix (Shepperd's method)."""
    r = np.asarray(r, dtype=np.float64)
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    return quat_normalize(np.array(q))


def yaw_of_quat(q: np.ndarray) -> float:
    """Heading about +y of a rotation (the agent's yaw), ignoring any pitch or roll."""
    forward = quat_to_matrix(q) @ np.array([0.0, 0.0, -1.0])
    return math.atan2(-forward[0], -forward[2])


def yaw_towards(origin: np.ndarray, target: np.ndarray) -> float:
    """Yaw that makes an agent at ``origin`` face ``target`` (both world points)."""
    d = np.asarray(target, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    return math.atan2(-d[0], -d[2])


def rotation_x(angle: float) -> np.ndarray:
    """3×3 rotation about the x axis (positive tilts the camera's view upward)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def camera_to_world(
    agent_position: np.ndarray, agent_rotation: np.ndarray, camera_height: float, tilt_deg: float
) -> np.ndarray:
    """4×4 ``T_world_cam`` of a camera mounted ``camera_height`` above the agent, pitched by
    ``tilt_deg`` (negative looks down), with OpenCV camera axes."""
    r_agent = quat_to_matrix(agent_rotation)
    r_cam = r_agent @ rotation_x(math.radians(tilt_deg)) @ _CV_TO_AGENT
    t = np.eye(4)
    t[:3, :3] = r_cam
    t[:3, 3] = np.asarray(agent_position, dtype=np.float64) + r_agent @ np.array([0.0, camera_height, 0.0])
    return t


def floor_xy(points: np.ndarray) -> np.ndarray:
    """World points (..., 3) → floor coordinates (..., 2) = (x, z)."""
    points = np.asarray(points)
    return points[..., [0, 2]]


def check_pose_matrix(t: np.ndarray, name: str = "camera pose") -> np.ndarray:
    """Validate a 4×4 rigid transform; raises ``ValueError`` naming the problem."""
    t = np.asarray(t, dtype=np.float64)
    if t.shape != (4, 4):
        raise ValueError(f"{name} must be a 4x4 matrix, got shape {t.shape}")
    if not np.isfinite(t).all():
        raise ValueError(f"{name} contains non-finite values")
    r = t[:3, :3]
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-4) or abs(np.linalg.det(r) - 1.0) > 1e-4:
        raise ValueError(f"{name} rotation is not orthonormal with determinant 1")
    return t
