"""Settings of the perception backends (owned by ``metanav.perception``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PerceptionConfig:
    backend: str = "gt"  # gt | yolo-world-sam
    miss_rate: float = 0.0
    confusion_rate: float = 0.0
    yolo_world_weights: str = ""
    sam_weights: str = ""
