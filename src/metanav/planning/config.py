"""Settings of D2 history-aware planning (owned by ``metanav.planning``).

α, β, γ, λ, σ are not given by the paper; the defaults are DESIGN.md §1's starting points (tuning on
development seeds is recorded in ``docs/agent.md``). The baselines of the paper's Tables 5 and 7 are
values of ``selection`` / ``replan_interval`` here, never separate planners.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PlannerConfig:
    alpha: float = 1.0  # weight of the VLM's semantic score s_sem ∈ [0, 1] (Eq. 3)
    beta: float = 0.3  # weight of the min-max normalised travel cost c_geo ∈ [0, 1] (Eq. 3)
    gamma: float = 0.5  # weight of the episodic penalty p_ep (Eq. 3, 4)
    decay_lambda: float = 0.95  # λ per step: a visit k steps ago weighs λ^k (Eq. 4)
    sigma_m: float = 1.0  # σ, the radius of the Gaussian repulsion around a visited position (Eq. 4)
    replan_interval: int = 3  # N_replan (paper: 3): steps committed to f* without a model call
    # How f* is chosen: "utility" (MetaNav, argmax U), "greedy" (argmax s_sem: the greedy-VLM
    # ablation and the 3D-Mem-like step-wise baseline), "nearest" and "random" (sanity floors that
    # make no scoring call).
    selection: str = "utility"
    # c_geo's distance: "path" = length of the path planned on the agent's own navigable map (what the
    # robot will actually walk; a frontier behind a wall is far), "euclidean" = straight 2D distance
    # (the paper's literal wording). Path falls back to Euclidean for a frontier only when the agent's
    # map has no navigable cell near the agent itself (the very first step).
    geo_cost: str = "path"
    # A waypoint counts as reached within this 2D distance of the frontier's approach point; the
    # paper re-queries the VLM "when the frontier is reached". 0.5 m = half a step.
    reach_radius_m: float = 0.5
    # When the committed frontier's id disappears (the map re-segmented it as the agent walked in),
    # the nearest current frontier whose centroid lies within this distance of the old one is taken
    # as the same frontier, moved: the commitment continues without a model call (the paper re-asks
    # only when the interval expires or the frontier is reached). Farther: it was explored → replan.
    follow_radius_m: float = 2.0
    # Waypoints the agent failed to reach (no path on its map, or blocked twice in a row) are skipped
    # for this many steps, then may be tried again (the map may have opened a way meanwhile).
    unreachable_ttl_steps: int = 15
    # Seed of the random-frontier floor (combined with the episode id so episodes differ).
    random_seed: int = 0
