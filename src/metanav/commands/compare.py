"""``metanav compare A B …``: finished runs side by side, and each against the first on the same episodes.

Each argument is a run folder (``summary.json`` + ``episodes.jsonl``) or an ablate / sweep folder, whose
runs (its sub-folders) are all compared. Rows are labelled with the configuration name the run was
made with. Runs that differ in benchmark, episodes, seed, protocol, motion, sensor or step budget are
refused (the keys are named); ``--allow-mismatch`` compares them anyway under a loud warning. The
paired block (:mod:`metanav.evaluation.scoring.paired`) is printed as a table, or as JSON with ``--json``.
``--sensitivity NAME`` also plots SR/SPL against a setting read from each run's config (Figures
5–6 from one ``eval`` per value: ``sweep`` refuses report seeds).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

NAME = "compare"
HELP = "compare finished runs (or the runs of an ablate / sweep folder): side by side and paired against the first"
EXAMPLE = "metanav compare outputs/ablate/goat --out outputs/compare/ablate"

# summary key -> how it is read; runs that differ in any of these are not comparable
CHECKED_SETTINGS = ("seed", "protocol", "motion", "max_steps", "sensor", "data")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("runs", nargs="+", metavar="DIR",
                        help="run folders written by metanav eval / ablate / sweep, or an ablate / sweep folder")
    parser.add_argument("--reference", default=None, metavar="LABEL",
                        help="configuration the others are paired against (default: the first run)")
    parser.add_argument("--json", action="store_true", help="print the comparison as JSON (paired Δ with CIs) instead of tables")
    parser.add_argument("--allow-mismatch", action="store_true",
                        help="compare runs whose benchmark, episodes, seed, protocol, sensor or step budget differ (warns)")
    parser.add_argument("--out", default=None, metavar="DIR", help="also write compare.md, compare.json, report.html and plots here")
    parser.add_argument("--sensitivity", default=None, metavar="NAME",
                        help="also plot SR/SPL against this setting, read from each run's config.yaml (replan_interval, "
                             "buffer_size or a config key): Figures 5-6 from one eval per value, where sweep refuses "
                             "report seeds (needs --out)")


def run_folders(paths: list[str]) -> list[Path]:
    """Every run folder named: a folder with ``summary.json`` itself, else its sub-folders that have one."""
    from metanav.evaluation.run.rundir import SUMMARY_FILE

    out: list[Path] = []
    for text in paths:
        path = Path(text)
        if not path.is_dir():
            raise ValueError(f"{path} is not a folder (give run folders or an ablate / sweep folder)")
        if (path / SUMMARY_FILE).is_file():
            out.append(path)
            continue
        subs = _experiment_order(path, sorted(p.parent for p in path.glob(f"*/{SUMMARY_FILE}")))
        if not subs:
            raise ValueError(f"{path} holds no finished run ({SUMMARY_FILE} in it or in its sub-folders)")
        out.extend(subs)
    if len(out) < 2:
        raise ValueError(f"compare needs at least two finished runs, got {len(out)} ({', '.join(map(str, out))})")
    return out


def _experiment_order(folder: Path, subs: list[Path]) -> list[Path]:
    """An ablate / sweep folder's runs in the experiment's own order (its reference first), as its
    ``paired.json`` lists them; alphabetical for folders without one."""
    from metanav.evaluation.scoring.paired import PAIRED_FILE

    try:
        names = [name for _, name in json.loads((folder / PAIRED_FILE).read_text(encoding="utf-8"))["runs"]]
    except (OSError, ValueError, KeyError, TypeError):
        return subs
    rank = {name: i for i, name in enumerate(names)}
    return sorted(subs, key=lambda p: (rank.get(p.name, len(rank)), p.name))


def labels_of(dirs: list[Path], summaries: list[dict[str, Any]]) -> list[str]:
    """The configuration name of each run; a name used twice gets its folder added."""
    names = [str(s.get("agent") or d.name) for d, s in zip(dirs, summaries)]
    return [f"{n} ({d})" if names.count(n) > 1 else n for n, d in zip(names, dirs)]


def mismatches(labels: list[str], summaries: list[dict[str, Any]], episode_sets: list[frozenset]) -> dict[str, dict[str, Any]]:
    """``{key: {label: value}}`` for every comparability key on which the runs differ."""
    values: dict[str, list[Any]] = {"benchmark": [s.get("benchmark") for s in summaries]}
    for key in CHECKED_SETTINGS:
        values[key] = [(s.get("settings") or {}).get(key, s.get(key)) for s in summaries]
    values["episodes"] = [f"{len(e)} subtasks" + ("" if e == episode_sets[0] else " (other episodes)") for e in episode_sets]
    out = {}
    for key, vals in values.items():
        if key == "episodes":
            if any(e != episode_sets[0] for e in episode_sets):
                out[key] = dict(zip(labels, vals))
        elif len({json.dumps(v, sort_keys=True) for v in vals}) > 1:
            out[key] = dict(zip(labels, vals))
    return out


def build_comparison(paths: list[str], reference: str | None = None, allow_mismatch: bool = False) -> dict[str, Any]:
    """The comparison as a JSON-ready dict (what ``--json`` prints); raises ``ValueError`` on runs
    that are not comparable unless ``allow_mismatch``."""
    from metanav.evaluation.scoring.paired import compare_records, load_records
    from metanav.evaluation.scoring.report import load_summary

    dirs = run_folders(paths)
    summaries = [load_summary(d) for d in dirs]
    labels = labels_of(dirs, summaries)
    records = [load_records(d) for d in dirs]
    episode_sets = [frozenset((r.episode_key, r.subtask_index) for r in recs) for recs in records]
    ref_index = 0
    if reference is not None:
        if reference not in labels:
            raise ValueError(f"--reference {reference!r} is none of the runs: {', '.join(labels)}")
        ref_index = labels.index(reference)
    differing = mismatches(labels, summaries, episode_sets)
    if differing and not allow_mismatch:
        detail = "; ".join(f"{k}: " + ", ".join(f"{lab}={v}" for lab, v in vals.items()) for k, vals in differing.items())
        raise ValueError(
            f"runs are not comparable, they differ in {', '.join(differing)} ({detail}); "
            "compare runs made on the same episodes with the same settings, or pass --allow-mismatch"
        )
    ref_summary = summaries[ref_index]
    samples = int(ref_summary.get("bootstrap_samples", 1000))
    level = float(ref_summary.get("ci_level", 0.95))
    by_config = {}
    for i, label in enumerate(labels):
        if i == ref_index:
            continue
        by_config[label] = compare_records(
            records[ref_index], records[i], reference_label=labels[ref_index], candidate_label=label,
            samples=samples, level=level, seed=int((ref_summary.get("settings") or {}).get("seed", 0)),
        )
    runs = [
        {
            "label": label, "dir": str(d), "benchmark": s.get("benchmark"), "episodes": s.get("episodes"),
            "subtasks": s.get("subtasks"), "split": s.get("split"), "protocol": s.get("protocol"),
            "motion": s.get("motion"), "settings": s.get("settings"), "headline": s.get("headline"),
            "by_protocol": s.get("by_protocol"),
        }
        for label, d, s in zip(labels, dirs, summaries)
    ]
    first = next(iter(by_config.values()), None)
    return {
        "reference": labels[ref_index],
        "runs": runs,
        "mismatches": differing,
        "paired": first,
        "paired_by_configuration": by_config,
    }


def _warn(differing: dict[str, dict[str, Any]]) -> None:
    for key, vals in differing.items():
        shown = ", ".join(f"{lab}={v}" for lab, v in vals.items())
        print(f"WARNING: runs differ in {key} ({shown}): the comparison is not like for like", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    from metanav.evaluation.scoring.paired import paired_markdown
    from metanav.evaluation.scoring.report import comparison_table, load_summary

    if args.sensitivity and not args.out:
        raise ValueError("--sensitivity writes a plot: give --out DIR too")
    if args.out:
        check_compare_out(Path(args.out))  # before any work, so a refused folder is left untouched
    result = build_comparison(args.runs, args.reference, args.allow_mismatch)
    _warn(result["mismatches"])
    if args.json:
        print(json.dumps(result, indent=2, allow_nan=False))
    rows = [(r["label"], load_summary(Path(r["dir"]))) for r in result["runs"]]
    table = comparison_table(rows, first_header="configuration")
    paired = paired_markdown(list(result["paired_by_configuration"].values()))
    first = rows[0][1]
    conventions = (f"Protocol `{first.get('protocol', 'paper')}`, motion `{first.get('motion', 'shortest-path')}`, "
                   f"split `{first.get('split', 'development')}`.")
    if not args.json:
        print(table)
        print()
        print(paired)
        print(conventions)
    # read and checked before anything is written, so a refused setting leaves --out as it was
    points = sensitivity_points(args.sensitivity, [Path(r["dir"]) for r in result["runs"]]) if args.sensitivity else None
    if args.out:
        _write_out(Path(args.out), result, rows, table, paired, conventions)
    if points is not None:
        print(f"written: {write_sensitivity(Path(args.out), args.sensitivity, points)}", file=sys.stderr)
    return 0


def setting_of(run_dir: Path, key: str) -> Any:
    """The value of config key ``key`` (dotted) a finished run was made with (its config.yaml)."""
    import yaml
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from metanav.evaluation.run.rundir import CONFIG_FILE

    path = run_dir / CONFIG_FILE
    try:
        value = OmegaConf.select(OmegaConf.load(path), key, default=None)
    except (OSError, ValueError, yaml.YAMLError, OmegaConfBaseException) as exc:
        raise ValueError(f"{path}: cannot read the run's settings ({exc})") from None
    if value is None:
        raise ValueError(f"{path} has no setting {key}: --sensitivity needs runs that all record it")
    if not isinstance(value, (bool, int, float, str)):
        raise ValueError(  # noqa: TRY004 - bad input from a file: the CLI prints a ValueError as one line
            f"{key} in {path} is a list or group of settings, not one value: name a single setting")
    return value


def sensitivity_points(param: str, dirs: list[Path]) -> list[tuple[Any, Path]]:
    """(value of the setting, run folder) per run, in value order; two runs with one value are
    refused (which would the curve show?)."""
    from metanav.evaluation.run.experiments import sweep_key

    key = sweep_key(param)
    points = [(setting_of(d, key), d) for d in dirs]
    values = [v for v, _ in points]
    if len({json.dumps(v) for v in values}) < len(values):
        raise ValueError(f"two runs share a value of {key} ({', '.join(map(str, values))}): give one run per value")
    numeric = all(isinstance(v, (int, float)) for v in values)
    return sorted(points, key=lambda vd: vd[0] if numeric else str(vd[0]))


def write_sensitivity(out: Path, param: str, points: list[tuple[Any, Path]]) -> Path:
    """``sensitivity_<param>.png`` in ``out``: SR/SPL with CIs against the setting, one point per run."""
    from metanav.evaluation.scoring.report import load_summary
    from metanav.viz.plots import plot_sensitivity

    out.mkdir(parents=True, exist_ok=True)
    return plot_sensitivity(param, [v for v, _ in points], [load_summary(d) for _, d in points],
                            out / f"sensitivity_{param}.png")


def check_compare_out(out: Path) -> None:
    """Refuse an ``--out`` whose reports compare did not write: a run folder of ``eval``, an
    ablate / sweep folder, or a folder with a report.md / report.html but no compare.json."""
    from metanav.evaluation.run.rundir import (
        COMPARISON_FILE,
        CONFIG_FILE,
        EPISODES_FILE,
        EXPERIMENT_FILE,
        PAGE_FILE,
        REPORT_FILE,
        SUMMARY_FILE,
        RunDirError,
        check_out_path,
    )

    check_out_path(out)
    if any((out / name).is_file() for name in (CONFIG_FILE, EPISODES_FILE, SUMMARY_FILE)):
        raise RunDirError(f"{out} is the run folder of one evaluation; give compare a folder of its own with --out")
    if (out / EXPERIMENT_FILE).is_file():
        raise RunDirError(f"{out} holds an ablate / sweep experiment; give compare a folder of its own with --out")
    foreign = [name for name in (REPORT_FILE, PAGE_FILE) if (out / name).exists()]
    if foreign and not (out / COMPARISON_FILE).is_file():
        raise RunDirError(f"{out} holds {', '.join(foreign)} that compare did not write; use another --out")


def _write_out(out: Path, result: dict[str, Any], rows: list, table: str, paired: str, conventions: str) -> None:
    from metanav.evaluation.run.rundir import COMPARISON_FILE
    from metanav.viz.plots import plot_calls, plot_configurations

    out.mkdir(parents=True, exist_ok=True)
    by_name = dict(rows)
    plot_configurations(by_name, out / "compare_sr_spl.png", title="comparison (95% CI)")
    plot_calls(by_name, out / "compare_calls.png")
    sources = "\n".join(f"- {r['label']}: `{r['dir']}`" for r in result["runs"])
    warning = "".join(
        f"\n> **Warning:** the runs differ in {k}: " + ", ".join(f"{lab}={v}" for lab, v in vals.items()) + "\n"
        for k, vals in result["mismatches"].items()
    )
    bench = rows[0][1].get("benchmark", "")
    (out / "compare.md").write_text(
        f"# Comparison ({bench})\n{warning}\n{table}\n\n{paired}\n{conventions}\n\nRuns:\n{sources}\n\n"
        "![SR/SPL](compare_sr_spl.png)\n\n![calls](compare_calls.png)\n", encoding="utf-8")
    (out / COMPARISON_FILE).write_text(json.dumps(result, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    from metanav.viz.html import write_comparison_page

    page = write_comparison_page(out, [(r["label"], Path(r["dir"])) for r in result["runs"]],
                                 result["paired_by_configuration"], title=f"Comparison ({bench})",
                                 reference=result["reference"])
    print(f"written: {out / 'compare.md'}, {out / COMPARISON_FILE}, {page}", file=sys.stderr)
