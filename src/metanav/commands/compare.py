"""``metanav compare DIR1 DIR2 …``: a side-by-side table of finished runs (and a plot)."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "compare"
HELP = "compare finished run folders side by side (SR/SPL or LLM-Match/LLM-SPL with CIs, calls, wandering)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("runs", nargs="+", metavar="DIR", help="run folders written by metanav eval / ablate / sweep")
    parser.add_argument("--out", default=None, metavar="DIR", help="also write compare.md, report.html and plots here")


def _labels(dirs: list[Path], summaries: list[dict]) -> list[str]:
    names = [s.get("agent") or d.name for d, s in zip(dirs, summaries)]
    if len(set(names)) < len(names):
        names = [d.name if d.name else str(d) for d in dirs]
    if len(set(names)) < len(names):
        names = [str(d) for d in dirs]
    return names


def run(args: argparse.Namespace) -> int:
    from metanav.evaluation.report import comparison_table, load_summary
    from metanav.viz.plots import plot_calls, plot_configurations

    dirs = [Path(d) for d in args.runs]
    summaries = [load_summary(d) for d in dirs]
    benchmarks = {s["benchmark"] for s in summaries}
    if len(benchmarks) > 1:
        raise ValueError(f"runs are on different benchmarks ({', '.join(sorted(benchmarks))}); compare one benchmark at a time")
    labels = _labels(dirs, summaries)
    table = comparison_table(list(zip(labels, summaries)), first_header="run")
    print(table)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        by_name = dict(zip(labels, summaries))
        plot_configurations(by_name, out / "compare_sr_spl.png", title="comparison (95% CI)")
        plot_calls(by_name, out / "compare_calls.png")
        sources = "\n".join(f"- {n}: `{d}`" for n, d in zip(labels, dirs))
        (out / "compare.md").write_text(
            f"# Comparison ({benchmarks.pop()})\n\n{table}\n\nRuns:\n{sources}\n\n"
            "![SR/SPL](compare_sr_spl.png)\n\n![calls](compare_calls.png)\n", encoding="utf-8")
        from metanav.viz.html import write_comparison_page

        page = write_comparison_page(out, list(zip(labels, dirs)), None, title=f"Comparison ({summaries[0]['benchmark']})")
        print(f"\nwritten: {out / 'compare.md'}, {page}")
    return 0
