"""Algorithm 1, Phase 4: the planning-cycle entries of the short-term buffer B_st.

A *planning cycle* is the segment τ_t the agent executes toward one waypoint (a frontier f*, a
localized target, a look-around). Each cycle becomes one entry ⟨position, action, rationale⟩ of
B_st, carrying the unknown volume (m³) the segment revealed; B_st summarizes itself into S_lt when it
holds K entries (:class:`metanav.reflection.memory.EpisodicMemory`). Repeated steps of one cycle add
footprints to P_visited only (the agent logs those every step).
"""

from __future__ import annotations

import numpy as np

from metanav.agent.subtask import SubtaskLog
from metanav.reflection.memory import EpisodicMemory
from metanav.types import EpisodicEntry


class PlanningCycles:
    """The cycle being executed (not yet in B_st) and its hand-over to the episodic memory."""

    def __init__(self, memory: EpisodicMemory, episodic_memory: bool, log: SubtaskLog) -> None:
        self._memory = memory
        self._episodic_memory = bool(episodic_memory)  # False: "w/o episodic memory", nothing enters B_st
        self._log = log
        self.open_entry: EpisodicEntry | None = None
        self._open_volume_m3: float | None = None

    def clear(self) -> None:
        """A new episode: no cycle is open (an open cycle survives a GOAT subtask change)."""
        self.open_entry = None
        self._open_volume_m3 = None

    def open(
        self, step: int, position: np.ndarray, action: str, rationale: str, frontier_id: int | None,
        unknown_volume_m3: float,
    ) -> None:
        """Close the previous cycle into B_st and open a new one, unless this step continues it."""
        cur = self.open_entry
        if cur is not None and cur.action == action and cur.frontier_id == frontier_id:
            return
        self.close(unknown_volume_m3)
        self.open_entry = EpisodicEntry(
            step=step, position=np.asarray(position, dtype=np.float64).copy(), action=action,
            rationale=rationale[:500], frontier_id=frontier_id,
        )
        self._open_volume_m3 = unknown_volume_m3

    def close(self, unknown_volume_m3: float) -> None:
        """End the open cycle: record what it revealed and add it to B_st (may summarize into S_lt)."""
        cur = self.open_entry
        if cur is None:
            return
        if self._open_volume_m3 is not None:
            cur.unknown_gain = round(float(self._open_volume_m3 - unknown_volume_m3), 3)
        self.open_entry = None
        if not self._episodic_memory:
            return
        if self._memory.add(cur):  # B_st was full: summarized into S_lt (latency: the ledger's)
            self._log.decision("summary", None, self._memory.long_term[:300])
