"""Settings of D3 reflection and correction (owned by ``metanav.reflection``).

ε_gain, N_stag and T_cool are not given by the paper; the defaults are DESIGN.md §1's starting points.
The ablations of the paper's Table 5 are switches here (``enabled``, ``summarize``,
``episodic_memory``), not separate code paths.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ReflectionConfig:
    enabled: bool = True  # D3 stagnation detection + LLM reflection (False = "w/o reflection")
    buffer_size: int = 5  # K (paper: 5): short-term buffer capacity
    # When B_st reaches K the LLM compresses it into S_lt and B_st is cleared. False = "w/o long-term
    # summary": no summary call, the buffer just slides over the K most recent entries.
    summarize: bool = True
    # False = "w/o episodic memory": reflection is called with the instruction only (no B_st, no
    # S_lt) and no summaries are made. The footprint set P_visited still feeds p_ep (that is D2).
    episodic_memory: bool = True
    # ε_gain: a step whose unknown volume shrank by less than this is "no progress" (Eq. 5). At the
    # 0.1 m voxel size one metre of walking into new space typically reveals several m³.
    epsilon_gain_m3: float = 0.5
    n_stag: int = 3  # N_stag: consecutive low-gain steps that make a stagnation
    t_cool: int = 5  # T_cool: steps between two reflections
