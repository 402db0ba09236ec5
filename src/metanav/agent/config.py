"""Settings of the agent loop (Algorithm 1) and its variants (owned by ``metanav.agent``).

Every baseline and ablation is one ``configs/agents/<name>.yaml`` that sets fields here and in
``planner`` / ``reflection``; the agent code is the same for all of them.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class AgentConfig:
    name: str = "metanav"
    max_steps: int = 50  # per subtask (paper: 50); EQA answers at the last step at the latest
    # Phase 1 (known-target navigation). False skips it: the agent only explores.
    known_target: bool = True
    # Phase 1 asks the backend again only when M_sem gained or relabelled an object, and at most once
    # per this many steps; 0 = once per planning cycle (planner.replan_interval), as Algorithm 1 runs
    # Phase 1 per cycle. A new subtask always checks at its first step.
    target_check_interval: int = 0
    # D1 persistence. False = "w/o spatial memory": the map is rebuilt from the current step's views
    # only, so frontiers and objects are those of the current observation.
    spatial_memory: bool = True
    # Stop (GOAT/OVON) or answer (EQA) once the agent is this close (2D) to the localized target's
    # bounding box, or as close as its map lets it get. Success is 1.0 m to a view point (DESIGN §3),
    # and view points lie around the object, so 0.8 m from the box leaves margin.
    stop_radius_m: float = 0.8
    # A target the backend localized but the agent could not approach (no path, blocked) is given up
    # after this many steps without getting closer; exploration resumes and the failure is recorded.
    approach_patience_steps: int = 6
    # With no frontier at all, turn to look this many times (each a views_per_step sweep) toward the
    # largest unknown direction before ending the subtask gracefully.
    empty_frontier_patience: int = 3
    # Revisit diagnostic: a step counts as a revisit if it ends within this distance of a position
    # visited more than ``revisit_min_gap_steps`` steps earlier.
    revisit_radius_m: float = 0.5
    revisit_min_gap_steps: int = 3
