"""The typed configuration of a MetaNav run: one structured OmegaConf tree built from dataclasses.

Each package owns the dataclass of its section (``mapping/config.py`` …); this module composes them,
applies a preset (``configs/presets/<name>.yaml``), an agent variant (``configs/agents/<name>.yaml``)
and ``key=value`` overrides, in that order. The tree is in struct mode, so an override of a key that
does not exist is an error that names the key — before any episode runs.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, is_dataclass
from difflib import get_close_matches
from importlib import resources
from pathlib import Path
from typing import Any, Union, get_args, get_origin, get_type_hints

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

from metanav.agent.config import AgentConfig
from metanav.envs.config import EnvConfig, SensorConfig, SimConfig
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
    env: EnvConfig = field(default_factory=EnvConfig)  # how moves are executed (env.motion)
    habitat: HabitatConfig = field(default_factory=HabitatConfig)  # habitat-sim env only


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
        raise ConfigError(f"{source}: {_plain_error(base, exc, _value_text(exc))}") from exc
    assert isinstance(merged, DictConfig)
    return merged


def parse_overrides(overrides: Iterable[str]) -> list[tuple[str, DictConfig]]:
    """``["planner.alpha=0.5", ...]`` → ``[(text, tree), ...]``, one small tree per override, so an
    error can name the very override it comes from; malformed entries raise ``ConfigError``."""
    out = []
    for item in overrides:
        key = item.partition("=")[0].strip()
        if "=" not in item or not key:
            raise ConfigError(f"override {item!r} is not of the form key=value (e.g. planner.alpha=0.5)")
        try:
            out.append((item, OmegaConf.from_dotlist([item])))
        except Exception as exc:  # the YAML parser's errors vary; each means an unreadable value
            raise ConfigError(f"override {item!r}: the value cannot be read ({exc})") from exc
    return out


def _apply_overrides(cfg: DictConfig, overrides: Iterable[str]) -> DictConfig:
    for item, tree in parse_overrides(overrides):
        key, _, value = item.partition("=")
        try:
            cfg = OmegaConf.merge(cfg, tree)
        except (ConfigKeyError, ConfigAttributeError, ValidationError) as exc:
            raise ConfigError(f"override {item}: {_plain_error(cfg, exc, repr(value), key.strip())}") from exc
        assert isinstance(cfg, DictConfig)
    return cfg


# --------------------------------------------------------------------------------------------------
# Errors in plain words (no OmegaConf internals)
# --------------------------------------------------------------------------------------------------

_TYPE_WORDS = {
    int: "a whole number (e.g. 3)",
    float: "a number (e.g. 0.5)",
    bool: "true or false",
    str: "text",
}


def _value_text(exc: Exception) -> str:
    value = getattr(exc, "value", None)
    return "nothing" if value is None else repr(value)


def _type_words(hint: Any) -> str:
    if hint in _TYPE_WORDS:
        return _TYPE_WORDS[hint]
    if is_dataclass(hint):
        return "a section of settings (set its keys one by one)"
    origin, args = get_origin(hint), get_args(hint)
    if origin in (list, tuple):
        return "a list, e.g. [a, b]"
    if origin is dict:
        return "a mapping, e.g. {a: 1}"
    if origin is Union or (origin is not None and type(None) in args):
        inner = [a for a in args if a is not type(None)]
        words = " or ".join(_type_words(a) for a in inner)
        return f"{words} or null" if type(None) in args else words
    return getattr(hint, "__name__", str(hint))


def _section(cfg: DictConfig, dotted: str) -> DictConfig | None:
    node = OmegaConf.select(cfg, dotted) if dotted else cfg
    return node if isinstance(node, DictConfig) else None


def _expected_type(cfg: DictConfig, key: str) -> str | None:
    parent_key, _, leaf = key.rpartition(".")
    parent = _section(cfg, parent_key)
    cls = OmegaConf.get_type(parent) if parent is not None else None
    if cls is None or not is_dataclass(cls):
        return None
    hint = get_type_hints(cls).get(leaf)
    return None if hint is None else _type_words(hint)


def _unknown_key(cfg: DictConfig, key: str) -> str:
    parent_key, _, leaf = key.rpartition(".")
    parent = _section(cfg, parent_key)
    where = f"section {parent_key}" if parent_key else "the top level"
    if parent is None:
        return f"there is no setting {key}"
    known = [str(k) for k in parent]
    close = get_close_matches(leaf, known, n=3)
    name = (lambda k: f"{parent_key}.{k}" if parent_key else k)
    if close:
        return f"there is no setting {key}; did you mean {' or '.join(name(c) for c in close)}?"
    return f"there is no setting {key}; {where} has: {', '.join(known)}"


def _plain_error(cfg: DictConfig, exc: Exception, value: str, key: str | None = None) -> str:
    """The key, the value and the expected type, in words."""
    full_key = str(getattr(exc, "full_key", None) or key or "")
    if isinstance(exc, (ConfigKeyError, ConfigAttributeError)):
        return _unknown_key(cfg, full_key)
    if _section(cfg, full_key) is not None:
        example = next(iter(_section(cfg, full_key).keys()), "key")  # type: ignore[union-attr]
        return f"{full_key} is a section, not a single value; set its keys, e.g. {full_key}.{example}=…"
    expected = _expected_type(cfg, full_key)
    if expected is None:
        return f"{full_key} cannot take {value}"
    return f"{full_key} takes {expected}, not {value}"


CONFIG_FILE_NAME = "config.yaml"  # what a run folder holds (metanav.evaluation.run.rundir.CONFIG_FILE)


def read_config_file(path: str | Path) -> DictConfig:
    """The settings of a saved config file (a run folder's ``config.yaml``, or the folder itself), as
    a tree not yet merged; ``ConfigError`` in one line when it is missing, unreadable, not YAML or
    holds no settings."""
    given = Path(path).expanduser()
    file = given / CONFIG_FILE_NAME if given.is_dir() else given
    if not file.is_file():
        where = f"{given} is a folder without {CONFIG_FILE_NAME}" if given.is_dir() else f"{file} does not exist"
        raise ConfigError(f"config file: {where}; give the {CONFIG_FILE_NAME} of a run folder")
    try:
        text = file.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"config file {file} is not a text file; give the {CONFIG_FILE_NAME} of a run folder") from None
    except OSError as exc:
        raise ConfigError(f"config file {file} cannot be read: {exc.strerror or exc}") from None
    try:
        tree = OmegaConf.create(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ConfigError(f"config file {file} is not valid YAML{where} ({problem}); give the {CONFIG_FILE_NAME} "
                          "of a run folder") from None
    if not isinstance(tree, DictConfig) or not len(tree):
        raise ConfigError(f"config file {file} holds no settings (a run folder's {CONFIG_FILE_NAME} has sections "
                          "such as eval: and planner:)")
    return tree


def load_config(
    preset: str = "fast", agent: str | None = None, overrides: Iterable[str] = (), *, base: str | Path | None = None
) -> MetaNavConfig:
    """Build the resolved, validated config. Raises ``ConfigError`` naming any unknown name or key.

    ``base``: a saved config file (:func:`read_config_file`) instead of ``preset``: the preset it
    names, then its settings (a run folder's ``config.yaml`` holds them all), then ``agent`` and
    ``overrides`` as usual.
    """
    cfg = OmegaConf.structured(MetaNavConfig)
    OmegaConf.set_struct(cfg, True)
    if base is not None:
        tree = read_config_file(base)
        preset = str(tree.get("preset") or "fast")
        cfg = _merge(cfg, _load_named("presets", preset), f"preset {preset!r} (named by {base})")
        cfg = _merge(cfg, tree, f"config file {base}")
    else:
        cfg = _merge(cfg, _load_named("presets", preset), f"preset {preset!r}")
    cfg.preset = preset
    if agent is not None:
        cfg = _merge(cfg, _load_named("agents", agent), f"agent {agent!r}")
    cfg = _apply_overrides(cfg, overrides)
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
