"""The run folder: resolved config, the append-only episode log, and resuming after a crash.

Layout of ``DIR``: ``config.yaml`` (the resolved config), ``episodes.jsonl`` (one JSON line per
subtask; all lines of an episode are written with ONE write, then flushed and fsync'ed),
``summary.json``, ``report.md`` and ``pictures/``.

Crash safety: a run killed at any point (even ``kill -9``) leaves at worst a torn tail — a partial
last line, or only some subtask lines of the last episode. :func:`load_finished` keeps exactly the
episodes whose every subtask line is present and valid, rewrites the log to those (atomically, via a
temporary file and ``os.replace``), and the harness re-runs everything else. A finished episode is
never lost, a half-finished one is redone whole, and nothing is counted twice.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from metanav.config import ConfigError, MetaNavConfig, from_yaml, to_yaml
from metanav.evaluation.config import RUNTIME_ONLY_KEYS
from metanav.evaluation.records import SubtaskRecord

CONFIG_FILE = "config.yaml"
EPISODES_FILE = "episodes.jsonl"
SUMMARY_FILE = "summary.json"
REPORT_FILE = "report.md"
PICTURES_DIR = "pictures"


def _flatten(tree: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(tree, dict):
        out: dict[str, Any] = {}
        for key, value in tree.items():
            out.update(_flatten(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: tree}


def comparable(config: MetaNavConfig) -> dict[str, Any]:
    """The config as flat ``key -> value``, minus the settings that never change results."""
    flat = _flatten(OmegaConf.to_container(OmegaConf.structured(config)))
    for key in RUNTIME_ONLY_KEYS:
        flat.pop(f"eval.{key}", None)
    return flat


def config_differences(old: MetaNavConfig, new: MetaNavConfig) -> list[str]:
    """``["planner.alpha: 1.0 -> 0.5", ...]`` for every result-relevant key that differs."""
    a, b = comparable(old), comparable(new)
    return [f"{k}: {a.get(k)!r} -> {b.get(k)!r}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]


def prepare_run_dir(out_dir: Path, config: MetaNavConfig) -> None:
    """Create ``out_dir`` and write ``config.yaml`` after :func:`check_run_dir`."""
    out_dir = Path(out_dir)
    check_run_dir(out_dir, config)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / CONFIG_FILE
    if not path.is_file():
        _atomic_write(path, to_yaml(config))


def check_run_dir(out_dir: Path, config: MetaNavConfig) -> None:
    """Raise :class:`~metanav.config.ConfigError` naming the differing keys if ``out_dir`` holds a
    run of another config (or a log without a config); writes nothing."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"output path {out_dir} exists and is not a folder")
    path = out_dir / CONFIG_FILE
    if path.is_file():
        try:
            old = from_yaml(path.read_text())
        except Exception as exc:
            raise ConfigError(f"{path} is not a MetaNav config this version can read: {exc}") from exc
        diffs = config_differences(old, config)
        if diffs:
            shown = "; ".join(diffs[:8]) + (f"; … {len(diffs) - 8} more" if len(diffs) > 8 else "")
            raise ConfigError(
                f"output folder {out_dir} holds a run with a different config ({shown}); "
                "use another --out folder or the same settings to resume"
            )
    elif (out_dir / EPISODES_FILE).is_file():
        raise ConfigError(f"output folder {out_dir} has {EPISODES_FILE} but no {CONFIG_FILE}; refusing to mix runs")


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _parse_lines(raw: str) -> tuple[list[SubtaskRecord], int]:
    """Records of every well-formed line, and the number of lines dropped as torn or invalid."""
    records: list[SubtaskRecord] = []
    dropped = 0
    lines = raw.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    elif lines:
        lines.pop()  # no newline at the end: the last write was cut off
        dropped += 1
    for line in lines:
        if not line.strip():
            continue
        try:
            records.append(SubtaskRecord.from_dict(json.loads(line)))
        except (ValueError, TypeError):
            dropped += 1
    return records, dropped


def load_finished(path: Path) -> dict[str, list[SubtaskRecord]]:
    """Complete episodes in the log, ``episode_key -> records by subtask``; repairs the log.

    An episode counts only when subtask lines ``0 .. num_subtasks-1`` are all present; the first
    copy of a line wins if one were ever duplicated. The log is rewritten to exactly these episodes
    when anything was dropped, so the next append starts on a clean line.
    """
    path = Path(path)
    if not path.is_file():
        return {}
    raw = path.read_text(encoding="utf-8")
    records, dropped = _parse_lines(raw)
    groups: dict[str, dict[int, SubtaskRecord]] = {}
    for rec in records:
        slot = groups.setdefault(rec.episode_key, {})
        if rec.subtask_index in slot:
            dropped += 1
            continue
        slot[rec.subtask_index] = rec
    finished: dict[str, list[SubtaskRecord]] = {}
    for key, slot in groups.items():
        n = max(r.num_subtasks for r in slot.values())
        if sorted(slot) == list(range(n)):
            finished[key] = [slot[i] for i in range(n)]
        else:
            dropped += len(slot)
    if dropped:
        kept = [r for recs in finished.values() for r in recs]
        _atomic_write(path, "".join(_line(r) for r in kept))
    return finished


def _line(record: SubtaskRecord) -> str:
    return json.dumps(record.to_dict(), separators=(",", ":"), allow_nan=False) + "\n"


def append_episode(fh: Any, records: Iterable[SubtaskRecord]) -> None:
    """Append all subtask lines of one episode in ONE write, then flush and fsync."""
    text = "".join(_line(r) for r in records)
    fh.write(text)
    fh.flush()
    os.fsync(fh.fileno())


def write_json(path: Path, data: Any) -> None:
    _atomic_write(Path(path), json.dumps(data, indent=2, allow_nan=False) + "\n")
