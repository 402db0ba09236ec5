"""Algorithm 1, Phase 2: stagnation detection on the unknown-volume gain (Eq. 5) and reflection R_t.

The trigger is the :class:`~metanav.reflection.stagnation.StagnationDetector` (gain below ε_gain for
N_stag steps, at least T_cool steps after the last trigger); the correction is the
:class:`~metanav.reflection.reflector.Reflector`'s call with the instruction, S_lt and B_st. The
active R_t then enters every later frontier-scoring prompt (Phase 3).
"""

from __future__ import annotations

from metanav.agent.subtask import StepState, SubtaskLog
from metanav.reasoning.base import ReasoningBackend
from metanav.reflection.config import ReflectionConfig
from metanav.reflection.memory import EpisodicMemory
from metanav.reflection.reflector import Reflector
from metanav.reflection.stagnation import StagnationDetector
from metanav.types import EpisodicEntry


class ReflectionPhase:
    """Stagnation trigger and the reflection it asks for; ``enabled=False`` is "w/o reflection"."""

    def __init__(self, backend: ReasoningBackend, config: ReflectionConfig, memory: EpisodicMemory,
                 log: SubtaskLog) -> None:
        self.config = config
        self._memory = memory
        self._log = log
        self.stagnation = StagnationDetector(config.epsilon_gain_m3, config.n_stag, config.t_cool)
        self.reflector = Reflector(backend, config)

    def clear(self, new_episode: bool) -> None:
        """A new goal drops the active R_t (it was about the old goal); a new episode forgets all."""
        if new_episode:
            self.stagnation.reset()
        self.reflector.clear(forget_history=new_episode)

    def rebase(self, unknown_volume_m3: float) -> None:
        """A step that did not explore (Phase 1 acted): its gain must not count as stagnation."""
        self.stagnation.rebase(unknown_volume_m3)

    def stagnated(self, now: StepState) -> bool:
        """Update the gain history with this step; True when reflection should fire now."""
        return bool(self.config.enabled) and self.stagnation.update(now.unknown_volume_m3, now.t)

    def reflect(self, now: StepState, open_entry: EpisodicEntry | None) -> None:
        """GenerateReflection(B_st, S_lt, I_task): the new R_t becomes the active reflection."""
        request = self.reflector.build_request(
            now.instruction,
            self._memory,
            open_entry,
            now.frontiers,
            now.position,
            self.stagnation.gains[-max(self.config.n_stag, 1) * 2 :],
            now.objects,
            now.t,
        )
        result = self.reflector.reflect(request)
        r = result.reflection
        self._log.decision(
            "reflection", None, r.as_prompt_text(), status=result.status,
            avoid_regions=[list(map(float, a)) for a in r.avoid_regions], try_frontier_ids=list(r.try_frontier_ids),
        )
