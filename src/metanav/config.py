"""The typed configuration of a MetaNav run: one structured OmegaConf tree built from dataclasses.

Each package owns the dataclass of its section (``mapping/config.py`` …); this module composes them,
applies a preset (``configs/presets/<name>.yaml``), an agent variant (``configs/agents/<name>.yaml``)
and ``key=value`` overrides, in that order. The tree is in struct mode, so an override of a key that
does not exist is an error that names the key — before any episode runs.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

from metanav.agent.config import AgentConfig
from metanav.envs.config import SensorConfig, SimConfig
from metanav.envs.habitat_config import HabitatConfig
from metanav.evaluation.config import EvalConfig
from metanav.mapping.config import MappingConfig
from metanav.perception.config import PerceptionConfig
from metanav.planning.config import PlannerConfig
from metanav.reasoning.config import ReasoningConfig
from metanav.reflection.config import ReflectionConfig


@dataclass
class MetaNavConfig:
    preset: str = "fast"
    sensor: SensorConfig = field(default_factory=SensorConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    mapping: MappingConfig = field(default_factory=MappingConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    reasoning: ReasoningConfig = field(default_factory=ReasoningConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    reflection: ReflectionConfig = field(default_factory=ReflectionConfig)
    agent: AgentConfig = field(default_factory=AgentConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    habitat: HabitatConfig = field(default_factory=HabitatConfig)  # habitat-sim env only (issue 7)


class ConfigError(ValueError):
    """A configuration problem, with a message that names the offending preset, file or key."""


def _config_dir(kind: str) -> Path:
    return Path(str(resources.files("metanav") / "configs" / kind))


def available(kind: str) -> list[str]:
    """Names of the shipped presets (``kind="presets"``) or agent variants (``kind="agents"``)."""
    return sorted(p.stem for p in _config_dir(kind).glob("*.yaml"))


def _load_named(kind: str, name: str) -> DictConfig:
    path = _config_dir(kind) / f"{name}.yaml"
    if not path.is_file():
        label = "preset" if kind == "presets" else "agent"
        raise ConfigError(f"unknown {label} {name!r}; choose one of: {', '.join(available(kind))}")
    loaded = OmegaConf.load(path)
    assert isinstance(loaded, DictConfig)
    return loaded


def _merge(base: DictConfig, other: Any, source: str) -> DictConfig:
    try:
        merged = OmegaConf.merge(base, other)
    except (ConfigKeyError, ConfigAttributeError, ValidationError) as exc:
        raise ConfigError(f"{source}: {exc.msg if hasattr(exc, 'msg') else exc}") from exc
    assert isinstance(merged, DictConfig)
    return merged


def parse_overrides(overrides: Iterable[str]) -> DictConfig:
    """``["planner.alpha=0.5", ...]`` → a config tree; malformed entries raise ``ConfigError``."""
    items = list(overrides)
    for item in items:
        if "=" not in item or item.startswith("="):
            raise ConfigError(f"override {item!r} is not of the form key=value")
    return OmegaConf.from_dotlist(items)


def load_config(
    preset: str = "fast", agent: str | None = None, overrides: Iterable[str] = ()
) -> MetaNavConfig:
    """Build the resolved, validated config. Raises ``ConfigError`` naming any unknown name or key."""
    cfg = OmegaConf.structured(MetaNavConfig)
    OmegaConf.set_struct(cfg, True)
    cfg = _merge(cfg, _load_named("presets", preset), f"preset {preset!r}")
    cfg.preset = preset
    if agent is not None:
        cfg = _merge(cfg, _load_named("agents", agent), f"agent {agent!r}")
    cfg = _merge(cfg, parse_overrides(overrides), "override")
    obj = OmegaConf.to_object(cfg)
    assert isinstance(obj, MetaNavConfig)
    return obj


def to_yaml(config: MetaNavConfig) -> str:
    return OmegaConf.to_yaml(OmegaConf.structured(config))


def from_yaml(text: str) -> MetaNavConfig:
    """Inverse of :func:`to_yaml` (used to compare a run folder's config with a new run's)."""
    cfg = OmegaConf.merge(OmegaConf.structured(MetaNavConfig), OmegaConf.create(text))
    obj = OmegaConf.to_object(cfg)
    assert isinstance(obj, MetaNavConfig)
    return obj
