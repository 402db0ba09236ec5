"""Settings of the agent loop and its variants (owned by ``metanav.agent``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class AgentConfig:
    name: str = "metanav"
    max_steps: int = 50  # per subtask (paper: 50)
