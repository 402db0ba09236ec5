"""metanav.agent — the MetaNav agent (Algorithm 1) and every baseline/ablation as a configuration.

``build_agent(config, perception, reasoning)`` returns a :class:`~metanav.agent.base.NavigationAgent`.
The variant is chosen by the config (``configs/agents/<name>.yaml`` sets ``agent``, ``planner`` and
``reflection`` fields); there is one agent class for all of them. Heavy modules are imported lazily so
that ``import metanav.agent`` (done by the config module) stays cheap.
"""

from __future__ import annotations

from typing import Any

VARIANTS: tuple[str, ...] = (
    "metanav",
    "no-summary",
    "no-episodic-memory",
    "no-reflection",
    "greedy-vlm",
    "no-spatial-memory",
    "stepwise-vlm",
    "nearest-frontier",
    "random-frontier",
    "blind",
)


def build_agent(config: Any, perception: Any, reasoning: Any, spatial_memory: Any = None) -> Any:
    """The agent ``config`` describes, wired to a perception backend and a reasoning backend.

    ``spatial_memory`` defaults to a fresh :class:`metanav.mapping.SpatialMemory` built from
    ``config.mapping``; pass one only to share or instrument it.
    """
    from metanav.agent.metanav import MetaNavAgent

    for name, value in (("perception", perception), ("reasoning", reasoning)):
        if value is None:
            raise ValueError(f"build_agent needs a {name} backend, got None")
    if not callable(getattr(perception, "detect", None)):
        raise TypeError(f"perception must have detect(observation), got {type(perception).__name__}")
    for method in ("score_frontiers", "check_target", "reflect", "summarize", "answer"):
        if not callable(getattr(reasoning, method, None)):
            raise TypeError(f"reasoning backend {type(reasoning).__name__} lacks {method}()")
    if config.agent.name == "blind":  # OpenEQA's blind baseline: the question alone, zero steps
        from metanav.agent.blind import BlindAgent

        return BlindAgent(config, reasoning)
    return MetaNavAgent(config, perception, reasoning, spatial_memory)


__all__ = ["VARIANTS", "build_agent"]
