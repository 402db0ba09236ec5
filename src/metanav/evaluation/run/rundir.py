"""The run folder: resolved config, the append-only episode log, and resuming after a crash.

Layout of ``DIR``: ``config.yaml`` (the resolved config), ``episodes.jsonl`` (one JSON line per
subtask; all lines of an episode are written with ONE write, then flushed and fsync'ed),
``summary.json``, ``report.md`` and ``pictures/``.

Crash safety: a run killed at any point (even ``kill -9``) leaves at worst a torn tail — a partial
last line, or only some subtask lines of the last episode. :func:`load_finished` keeps exactly the
episodes whose every subtask line is present and valid, rewrites the log to those (atomically, via a
temporary file and ``os.replace``), and the harness re-runs everything else. A finished episode is
never lost, a half-finished one is redone whole, and nothing is counted twice.

Nothing recorded is overwritten: :func:`check_run_dir` runs before anything is written and refuses a
folder holding finished episodes of another config, a combined ablate/sweep folder, a comparison
(``metanav compare --out``), or results no run of this config wrote. A folder with no finished episode is fresh (a failed start never blocks
the corrected rerun), and a finished run with otherwise equal settings may grow: ``--episodes 100``
on a 30-episode folder appends episodes 30–99 (the episode lists are prefix-stable).
"""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from metanav.config import ConfigError, MetaNavConfig, from_yaml, to_yaml
from metanav.evaluation.config import RUNTIME_ONLY_KEYS
from metanav.evaluation.records import SubtaskRecord
from metanav.evaluation.wording import plural

CONFIG_FILE = "config.yaml"
EPISODES_FILE = "episodes.jsonl"
SUMMARY_FILE = "summary.json"
REPORT_FILE = "report.md"
PICTURES_DIR = "pictures"
# Written by ablate / sweep into their combined folder (the runs are its sub-folders).
EXPERIMENT_FILE = "experiment.json"
# Written by `metanav compare --out` (with compare.md and its own report.html): a comparison, not a run.
COMPARISON_FILE = "compare.json"
# The HTML page of a run, an experiment or a comparison (metanav.viz.html.PAGE_FILE).
PAGE_FILE = "report.html"
# The one result-relevant key a finished run may change: more episodes append to it (a run grows).
GROWABLE_KEY = "eval.episodes"


class RunDirError(ConfigError):
    """A run folder that cannot be used as asked; the message names the folder and what to do."""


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
    """Create ``out_dir`` and write ``config.yaml`` after :func:`check_run_dir`.

    The config is (re)written when the folder is fresh (no finished episode: a failed or corrected
    start) or the run grows (``eval.episodes`` raised); otherwise the folder's copy is kept, with
    the runtime settings (workers, progress …) of the run that made it.
    """
    out_dir = Path(out_dir)
    check_run_dir(out_dir, config)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / CONFIG_FILE
    if not path.is_file() or _differs(path, config):
        _atomic_write(path, to_yaml(config))


def _differs(path: Path, config: MetaNavConfig) -> bool:
    """Whether the folder's config differs from ``config`` in a result-relevant key (or is unreadable)."""
    try:
        return bool(config_differences(from_yaml(path.read_text(encoding="utf-8")), config))
    except (OSError, ValueError, OmegaConfBaseException, yaml.YAMLError):  # accepted as fresh: replaced
        return True


def check_out_path(out_dir: Path) -> None:
    """Raise :class:`RunDirError` when ``out_dir`` cannot be a run folder here: it is a file, one of
    its parents is a file, or the folder (or its nearest existing parent) is not writable."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise RunDirError(f"--out {out_dir} is a file, not a folder; give the path of a folder (it is created if missing)")
    existing = out_dir
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if existing != out_dir and not existing.is_dir():
        raise RunDirError(f"cannot create {out_dir}: {existing} is a file, not a folder; choose another --out")
    if not os.access(existing, os.W_OK | os.X_OK):
        where = "" if existing == out_dir else f" ({existing}, where it would be created)"
        raise RunDirError(f"cannot write to {out_dir}{where}: permission denied or read-only; choose a folder you can write to with --out")


def check_run_dir(out_dir: Path, config: MetaNavConfig) -> None:
    """Refuse, before anything is written, a folder whose results this run would overwrite.

    Accepted: a missing or empty folder, a folder with no finished episode (a start that failed
    counts as fresh, whatever config it left), the same run (resume), and the same run with more
    episodes (it grows: the first episodes are the same ones, see :func:`load_episodes`). Refused,
    with a :class:`RunDirError` naming the folder and what to do: a file, a read-only place, a
    combined ablate/sweep folder, a comparison folder of ``metanav compare``, finished episodes of another config (the differing keys are
    named), fewer episodes than are finished, and results (``report.md`` …) no run of this folder
    wrote. Writes nothing.
    """
    out_dir = Path(out_dir)
    check_out_path(out_dir)
    if not out_dir.is_dir():
        return
    if (out_dir / EXPERIMENT_FILE).is_file():
        raise RunDirError(
            f"{out_dir} holds a combined ablate/sweep report ({EXPERIMENT_FILE}); its runs are the "
            "sub-folders — give one of them, or a new folder, as --out"
        )
    if (out_dir / COMPARISON_FILE).is_file():
        raise RunDirError(
            f"{out_dir} holds a comparison written by metanav compare ({COMPARISON_FILE}, {PAGE_FILE}), not a run; "
            "give the run a folder of its own with --out"
        )
    finished = len(read_finished(out_dir / EPISODES_FILE)[0])
    path = out_dir / CONFIG_FILE
    if not path.is_file():
        if finished:
            raise RunDirError(f"{out_dir} has {EPISODES_FILE} but no {CONFIG_FILE}; refusing to mix runs — use another --out")
        foreign = [name for name in (SUMMARY_FILE, REPORT_FILE, PAGE_FILE, PICTURES_DIR) if (out_dir / name).exists()]
        if foreign:
            raise RunDirError(
                f"{out_dir} holds {', '.join(foreign)} but no {CONFIG_FILE}: results this run did not write "
                "and would overwrite; use another --out"
            )
        return
    if not finished:
        return  # fresh: nothing recorded yet, whatever config a failed start left
    try:
        old = from_yaml(path.read_text(encoding="utf-8"))
    except Exception as exc:  # any unreadable config refuses the folder, naming why
        raise RunDirError(f"{path} is not a MetaNav config this version can read ({exc}); use another --out") from exc
    diffs = [d for d in config_differences(old, config) if not d.startswith(f"{GROWABLE_KEY}:")]
    if diffs:
        shown = "; ".join(diffs[:8]) + (f"; … {len(diffs) - 8} more" if len(diffs) > 8 else "")
        raise RunDirError(
            f"output folder {out_dir} holds {plural(finished, 'finished episode')} of a different config ({shown}); "
            "use another --out folder or the same settings to resume"
        )
    if int(config.eval.episodes) < finished:
        raise RunDirError(
            f"output folder {out_dir} holds {plural(finished, 'finished episode')}; --episodes {config.eval.episodes} "
            f"would drop some from its summary (a run can grow, not shrink); ask for at least {finished} or use another --out"
        )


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


def read_finished(path: Path) -> tuple[dict[str, list[SubtaskRecord]], int]:
    """Complete episodes in the log (``episode_key -> records by subtask``) and the number of lines
    that are torn, invalid, duplicated or of an unfinished episode. Reads only; never writes.

    An episode counts only when subtask lines ``0 .. num_subtasks-1`` are all present; the first
    copy of a line wins if one were ever duplicated.
    """
    path = Path(path)
    if not path.is_file():
        return {}, 0
    raw = path.read_text(encoding="utf-8", errors="replace")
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
    return finished, dropped


def load_finished(path: Path) -> dict[str, list[SubtaskRecord]]:
    """:func:`read_finished`, and the log rewritten to exactly the finished episodes when anything
    was dropped, so the next append starts on a clean line."""
    finished, dropped = read_finished(path)
    if dropped:
        kept = [r for recs in finished.values() for r in recs]
        _atomic_write(Path(path), "".join(_line(r) for r in kept))
    return finished


def _line(record: SubtaskRecord) -> str:
    return json.dumps(record.to_dict(), separators=(",", ":"), allow_nan=False) + "\n"


def append_episode(fh: Any, records: Iterable[SubtaskRecord]) -> None:
    """Append all subtask lines of one episode in ONE write, then flush and fsync."""
    text = "".join(_line(r) for r in records)
    fh.write(text)
    fh.flush()
    os.fsync(fh.fileno())


def append_episode_to(path: Path, records: Iterable[SubtaskRecord]) -> None:
    """:func:`append_episode` to the log at ``path`` under an exclusive lock.

    Each worker appends its own episodes as soon as they finish, before it draws any picture of them
    (a drawer that fails or a worker killed while drawing then loses nothing); the lock keeps two
    workers' lines from interleaving."""
    with open(path, "a", encoding="utf-8") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            append_episode(fh, records)
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def write_json(path: Path, data: Any) -> None:
    _atomic_write(Path(path), json.dumps(data, indent=2, allow_nan=False) + "\n")
