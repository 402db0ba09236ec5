"""Settings of D1 spatial memory (owned by ``metanav.mapping``).

The paper gives none of these numbers (voxel size, truncation, clustering, association thresholds);
each default below says why it was chosen. Lengths are metres, volumes m³, heights are measured
from the floor under the agent's first pose (the agent's own height is known to it).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class MappingConfig:
    # --- volumetric TSDF map ---------------------------------------------------------------------
    voxel_size_m: float = 0.1  # DESIGN §1 starting point: doorways (~0.8 m) span 8 voxels
    truncation_m: float = 0.3  # TSDF band in front of a surface (3 voxels): smooths depth noise
    # Voxels at most this far *behind* a measured surface are updated (and become occupied). One
    # voxel: walls come out one voxel thick, never a 3-voxel shell that would swallow doorways.
    behind_surface_m: float = 0.1
    max_depth_m: float = 5.0  # returns beyond this are invalid (no update): far depth is noisy
    min_depth_m: float = 0.1  # returns nearer than this are invalid (sensor blind zone)
    max_weight: float = 64.0  # cap of the cumulative weight so late views can still correct a voxel
    # Free voxels need this much weight, so one grazing ray does not open a wall (1 = one sighting).
    min_weight: float = 1.0
    grow_margin_m: float = 2.0  # when a view leaves the grid, re-allocate with this much slack
    # Heights (from the floor) of the grid at start; it grows beyond them when a view needs it.
    initial_height_min_m: float = -0.5
    initial_height_max_m: float = 3.0
    initial_half_extent_m: float = 5.0  # initial grid: a 10 m × 10 m square around the first pose
    # Region over which |V_unk| is counted (feeds stagnation detection). It is fixed at the first
    # update around the first pose — never read from the simulator — so the count can only shrink.
    # 20 m half-extent covers the 80–300 m² houses and the usual HM3D floor; 0–2 m is where the
    # agent and the goal objects live.
    unknown_region_half_extent_m: float = 20.0
    unknown_region_height_m: float = 2.0
    # Depth of the region below the first floor. 0 for one-storey houses; for multi-storey scenes
    # set e.g. below 3.0 and height 5.5, so exploring another storey also shrinks |V_unk|.
    unknown_region_below_m: float = 0.0
    # The 2D maps are built for the storey the agent stands on: its floor is the agent's height,
    # snapped to voxels, once it differs from the last storey's by more than this (stairs, lifts).
    storey_change_m: float = 0.5
    # --- 2D navigable map at agent height --------------------------------------------------------
    agent_radius_m: float = 0.18  # same as SensorConfig.agent_radius_m (embedded and Habitat agent)
    agent_height_m: float = 1.5  # occupied voxels up to this height block the agent
    obstacle_min_height_m: float = 0.1  # lower occupied voxels are floor (bumps, rugs, depth noise)
    # --- frontiers -------------------------------------------------------------------------------
    frontier_band_height_m: float = 1.5  # frontier voxels are searched from the floor to this height
    min_frontier_cells: int = 4  # regions with fewer floor cells (0.04 m² at 0.1 m) are noise
    # A region whose unexplored side is an enclosed pocket smaller than this (behind a sofa, a corner
    # between furniture) is not worth a trip: going there reveals less than a doormat's area.
    min_unexplored_beyond_m2: float = 0.5
    frontier_match_distance_m: float = 1.5  # a region within this of an old one's centroid keeps its id
    # --- object-centric semantic map -------------------------------------------------------------
    object_voxel_m: float = 0.05  # resolution of the object point sets (finer than the TSDF)
    max_points_per_detection: int = 1500  # mask pixels back-projected per detection (strided): ~5× the
    # 5 cm voxels a chair face covers, so the point set is dense at any resolution
    max_points_per_object: int = 3000  # voxel-downsampled points kept per object (≈ 7.5 m² of surface)
    min_object_points: int = 15  # proposals with fewer valid depth points are dropped
    # Association score = overlap weight · 3D overlap + (1 − it) · colour-histogram similarity; a
    # proposal joins the best object scoring ≥ association_threshold whose centroid lies within
    # association_distance_m (plus the object's half size) — proximity AND appearance.
    association_overlap_weight: float = 0.6
    association_threshold: float = 0.45
    association_distance_m: float = 1.0
    min_visual_similarity: float = 0.25  # below this colour agreement two masks are never merged
    # A one-off object whose place was in clear view this many times without a detection is pruned.
    prune_min_misses: int = 2
    prune_max_detections: int = 1
    neighbour_radius_m: float = 2.5  # objects this close give the "near the bed" room context
    best_view_size: int = 256  # longest side of the stored best-view crops / frontier views
