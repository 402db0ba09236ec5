"""Settings of the reasoning backends (owned by ``metanav.reasoning``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ReasoningConfig:
    backend: str = "offline"  # offline | openai
    model: str = "gpt-4o"
    image_size: int = 360  # the paper downsamples VLM images to 360×360
