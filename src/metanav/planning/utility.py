"""The unified frontier utility of D2 (paper Eq. 3 and Eq. 4), vectorised with numpy.

``U(f) = α·s_sem(f) − β·c_geo(f) − γ·p_ep(f)`` where

* ``s_sem`` ∈ [0, 1] is the VLM's semantic score of the frontier (one batched call for all of them),
* ``c_geo`` is the min-max normalised 2D distance from the agent to the frontier (0 = nearest,
  1 = farthest of the current set),
* ``p_ep(f) = Σ_{τ<t} λ^(t−τ) exp(−‖p_f − p_τ‖² / 2σ²)`` is the temporally decaying Gaussian field of
  the logged footprints: older visits weigh less (λ), and a visit repels frontiers within about σ.

Points may be given as world points (…, 3) — the floor coordinates (x, z) are used — or directly as
floor coordinates (…, 2). Everything is computed for all frontiers at once (no Python loops), which is
what keeps the paper's "scoring & penalty" row at a few milliseconds.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _floor_points(points: Any, name: str) -> np.ndarray:
    """(N, 3) world points or (N, 2) floor points → (N, 2) floor coordinates (x, z)."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 1 and arr.size in (2, 3):
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        if arr.size == 0:
            return np.zeros((0, 2))
        raise ValueError(f"{name} must be an (N, 3) world or (N, 2) floor array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains non-finite values")
    return arr[:, [0, 2]] if arr.shape[1] == 3 else arr


def episodic_penalty(
    points: Any, visited: Any, visit_steps: Any, t: int, lam: float, sigma: float
) -> np.ndarray:
    """p_ep of each point (Eq. 4): Σ over visits τ < t of λ^(t−τ)·exp(−d²/2σ²).

    ``visited`` are the footprint positions P_visited and ``visit_steps`` the step τ each was logged
    at; visits at τ ≥ t do not count (the sum runs to t − 1). Returns an array of shape (N,).
    """
    if not (0.0 < lam <= 1.0):
        raise ValueError(f"decay lambda must lie in (0, 1], got {lam}")
    if not sigma > 0.0:
        raise ValueError(f"sigma must be positive, got {sigma}")
    p = _floor_points(points, "frontier points")
    v = _floor_points(visited, "visited positions")
    steps = np.asarray(visit_steps, dtype=np.float64).reshape(-1)
    if steps.shape[0] != v.shape[0]:
        raise ValueError(f"{v.shape[0]} visited positions but {steps.shape[0]} visit steps")
    if p.shape[0] == 0:
        return np.zeros(0)
    past = steps < t
    if not past.any():
        return np.zeros(p.shape[0])
    v, age = v[past], float(t) - steps[past]
    weights = np.power(lam, age)  # λ^(t−τ)
    d2 = ((p[:, None, :] - v[None, :, :]) ** 2).sum(axis=-1)  # (N, P)
    return np.exp(-d2 / (2.0 * sigma * sigma)) @ weights


def minmax_normalize(values: Any) -> np.ndarray:
    """(v − min) / (max − min); all zeros when every value is the same (no frontier is "farther")."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.size == 0:
        return v
    if not np.isfinite(v).all():
        raise ValueError("distances to normalise contain non-finite values")
    span = float(v.max() - v.min())
    if span <= 1e-12:
        return np.zeros_like(v)
    return (v - v.min()) / span


def euclidean_distances(origin: Any, points: Any) -> np.ndarray:
    """2D (floor) distances from ``origin`` to each point."""
    o = _floor_points(origin, "origin")[0]
    p = _floor_points(points, "points")
    return np.linalg.norm(p - o[None, :], axis=1)


def utility(
    s_sem: Any, c_geo: Any, p_ep: Any, alpha: float, beta: float, gamma: float
) -> np.ndarray:
    """U = α·s_sem − β·c_geo − γ·p_ep (Eq. 3), element-wise over frontiers."""
    s = np.asarray(s_sem, dtype=np.float64).reshape(-1)
    c = np.asarray(c_geo, dtype=np.float64).reshape(-1)
    e = np.asarray(p_ep, dtype=np.float64).reshape(-1)
    if not (s.shape == c.shape == e.shape):
        raise ValueError(f"s_sem, c_geo, p_ep must have one value per frontier: {s.shape}, {c.shape}, {e.shape}")
    return alpha * s - beta * c - gamma * e


def episodic_penalty_loop(
    points: Any, visited: Any, visit_steps: Any, t: int, lam: float, sigma: float
) -> np.ndarray:
    """The same p_ep written as the paper's double sum, one term at a time.

    Kept as the reference the vectorised version is tested and benchmarked against.
    """
    p = _floor_points(points, "frontier points")
    v = _floor_points(visited, "visited positions")
    steps = list(np.asarray(visit_steps).reshape(-1))
    out = np.zeros(p.shape[0])
    for i in range(p.shape[0]):
        total = 0.0
        for j in range(v.shape[0]):
            tau = float(steps[j])
            if tau >= t:
                continue
            d2 = float(((p[i] - v[j]) ** 2).sum())
            total += lam ** (t - tau) * np.exp(-d2 / (2.0 * sigma * sigma))
        out[i] = total
    return out
