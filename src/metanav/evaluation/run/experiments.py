"""Several runs over the same episodes — the paper's ablation table (Table 5) and sensitivity
curves (Figures 5–6) — each into its own sub-folder, plus a combined table and plots.

All configs are built and checked first, so a bad agent name or key fails before any episode runs;
the episodes are loaded once and shared, so every configuration sees exactly the same ones.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from metanav.config import ConfigError, MetaNavConfig
from metanav.evaluation.run import harness
from metanav.evaluation.run.harness import Factory
from metanav.evaluation.run.optional_outputs import OutputGuard
from metanav.evaluation.run.rundir import (
    COMPARISON_FILE,
    CONFIG_FILE,
    EPISODES_FILE,
    EXPERIMENT_FILE,
    PAGE_FILE,
    REPORT_FILE,
    RunDirError,
    check_out_path,
    write_json,
)
from metanav.evaluation.scoring.report import comparison_table
from metanav.evaluation.wording import plural

# Paper Table 5, in the paper's order: agent variant -> row label.
ABLATION_VARIANTS: dict[str, str] = {
    "metanav": "MetaNav (full architecture)",
    "no-summary": "D3 w/o long-term summary",
    "no-episodic-memory": "D3 w/o episodic memory",
    "no-reflection": "D3 w/o reflection",
    "greedy-vlm": "D2 w/o unified scoring (greedy VLM)",
    "no-spatial-memory": "D1 w/o spatial memory",
}

# Short sweep names (paper Figures 5–6 and friends) -> config keys; any dotted key works too.
SWEEP_PARAMS: dict[str, str] = {
    "replan_interval": "planner.replan_interval",
    "buffer_size": "reflection.buffer_size",
    "alpha": "planner.alpha",
    "beta": "planner.beta",
    "gamma": "planner.gamma",
    "decay_lambda": "planner.decay_lambda",
    "sigma": "planner.sigma_m",
    "max_steps": "agent.max_steps",
    "success_radius": "eval.success_radius_m",
}


def sweep_key(param: str) -> str:
    if param in SWEEP_PARAMS:
        return SWEEP_PARAMS[param]
    if "." in param:
        return param
    raise ConfigError(f"unknown sweep parameter {param!r}; use a config key (a.b) or one of: {', '.join(SWEEP_PARAMS)}")


def parse_values(text: str) -> list[str]:
    values = [v.strip() for v in text.split(",") if v.strip()]
    if not values:
        raise ConfigError(f"--values {text!r} names no value; give a comma-separated list like 1,2,3")
    if len(set(values)) != len(values):
        raise ConfigError(f"--values {text!r} repeats a value")
    return values


def run_many(
    items: Sequence[tuple[str, MetaNavConfig, Path]],
    *,
    factory: Factory | None = None,
    announce: bool = True,
) -> list[dict[str, Any]]:
    """Run every (label, config, folder) on the episodes of the first config; return summaries.
    ``announce``: say on stderr which configuration starts and how many are left."""
    if not items:
        raise ConfigError("nothing to run")
    from metanav.evaluation.run.version import current_fingerprint

    version = current_fingerprint()
    factory = factory if factory is not None else harness.DefaultFactory()
    # every run's checks before the first one starts (what --dry-run checks): a bad value in the
    # last configuration, or a folder of a different config, fails before anything is written
    episodes = harness.preflight_runs([(config, folder) for _, config, folder in items], factory=factory)
    summaries = []
    for i, (label, config, folder) in enumerate(items, start=1):
        left = len(items) - i
        after = f"{plural(left, 'configuration')} left after it" if left else "the last one"
        if announce:  # --quiet leaves it out (--no-progress keeps it: it is the run's outline, not a bar)
            print(f"configuration {i} of {len(items)}: {label} → {folder} ({after})", file=sys.stderr, flush=True)
        summaries.append(harness.run_checked(config, folder, episodes, factory, label=label, episodes_version=version))
    return summaries


def check_combined_dir(out: Path, kind: str, labels: Sequence[str]) -> None:
    """Refuse a combined folder whose report this experiment would overwrite without having written
    it: a run folder of ``metanav eval``, a comparison of ``metanav compare``, a folder with a foreign
    ``report.md`` or ``report.html``, another kind of
    experiment (``ablate`` vs ``sweep:<param>``), or one whose report has rows this run would drop."""
    out = Path(out)
    check_out_path(out)
    command = kind.split(":")[0]
    if (out / CONFIG_FILE).is_file() or (out / EPISODES_FILE).is_file():
        raise RunDirError(f"{out} is the run folder of one evaluation; give {command} a folder of its own with --out")
    if (out / COMPARISON_FILE).is_file():
        raise RunDirError(f"{out} holds a comparison written by metanav compare ({COMPARISON_FILE}, {PAGE_FILE}); "
                          f"give {command} a folder of its own with --out")
    marker = out / EXPERIMENT_FILE
    if marker.is_file():
        try:
            old = json.loads(marker.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise RunDirError(f"{marker} cannot be read ({exc}); use another --out") from exc
        if old.get("kind") != kind:
            raise RunDirError(f"{out} holds the results of `{old.get('kind')}`, not `{kind}`; use another --out")
        dropped = [lab for lab in old.get("labels", []) if lab not in labels]
        if dropped:
            raise RunDirError(
                f"{out} already reports {', '.join(dropped)}, which this run leaves out; add them back "
                "(an experiment folder can grow, not shrink) or use another --out"
            )
    else:
        foreign = [name for name in (REPORT_FILE, PAGE_FILE) if (out / name).exists()]
        if foreign:
            raise RunDirError(f"{out} holds {' and '.join(foreign)} that no ablate or sweep wrote; use another --out")


def write_combined(
    out: Path, title: str, rows: list[tuple[str, dict[str, Any]]], first_header: str, extra_md: str = "",
    kind: str = "ablate",
) -> str:
    """``<out>/report.md`` with the combined table, plus the SR/SPL and calls plots, and the
    ``experiment.json`` marker (``kind`` and row labels) that :func:`check_combined_dir` reads."""
    from metanav.viz.plots import plot_calls, plot_configurations

    out.mkdir(parents=True, exist_ok=True)
    write_json(out / EXPERIMENT_FILE, {"kind": kind, "labels": [label for label, _ in rows]})
    table = comparison_table(rows, first_header=first_header)
    by_name = dict(rows)
    guard = OutputGuard()  # the plots and the page are optional: each run's records and summary are written
    guard.attempt("plot of SR/SPL by configuration", plot_configurations, by_name, out / "sr_spl_by_configuration.png",
                  title=title)
    guard.attempt("plot of calls per episode", plot_calls, by_name, out / "calls_per_episode.png")
    n = {s["episodes"] for _, s in rows}
    subtasks = {s["subtasks"] for _, s in rows}
    first = rows[0][1]
    st = first["settings"]
    episodes_word = "episode" if n == {1} else "episodes"
    subtasks_word = "subtask" if subtasks == {1} else "subtasks"
    text = (
        f"# {title}\n\n{table}\n\nEach row: {', '.join(map(str, sorted(n)))} {episodes_word} (the same ones; "
        f"{', '.join(map(str, sorted(subtasks)))} {subtasks_word}), mean [95% bootstrap CI over episodes]. "
        f"Preset `{first['preset']}`, reasoning `{first['reasoning']}`, perception `{first['perception']}`, "
        f"≤ {st['max_steps']} steps per subtask, success radius {st['success_radius_m']} m, data: {st['data']}, "
        f"seed {st['seed']}.\n\n"
        f"{extra_md}![SR/SPL by configuration](sr_spl_by_configuration.png)\n\n"
        "![calls per episode](calls_per_episode.png)\n"
    )
    versions = sorted({v for _, s in rows for v in [*s.get("code_versions", []), s.get("episodes_code_version")] if v})
    if len(versions) > 1:
        text += (
            f"\n> **Warning:** the rows ran on {len(versions)} code versions ({', '.join(versions)}); "
            "the code changed between configurations, so differences may not be the configurations'.\n"
        )
    from metanav.viz.html import write_experiment_page

    guard.attempt("comparison page (report.html)", write_experiment_page, out, rows, title)  # links into each run's page
    text += "".join(f"\n> **Not written:** {f.describe()}\n" for f in guard.failures)
    (out / "report.md").write_text(text, encoding="utf-8")
    return table
