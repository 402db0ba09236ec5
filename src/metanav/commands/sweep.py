"""``metanav sweep --param replan_interval --values 1,2,3,4,5``: sensitivity curves (Figures 5–6)."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "sweep"
HELP = "sweep one setting over values on the same episodes (paper Figures 5-6) and plot the curves"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from metanav.evaluation.cli_options import add_run_arguments

    add_run_arguments(parser)
    parser.add_argument("--param", required=True,
                        help="replan_interval, buffer_size, alpha, beta, gamma, … or any config key (planner.sigma_m)")
    parser.add_argument("--values", required=True, metavar="V1,V2,…", help="comma-separated values")
    parser.add_argument("--out", default=None, metavar="DIR", help="folder (default outputs/sweep/<benchmark>-<param>)")


def run(args: argparse.Namespace) -> int:
    from metanav.evaluation.cli_options import build_config
    from metanav.evaluation.experiments import parse_values, run_many, sweep_key, write_combined
    from metanav.viz.plots import plot_sensitivity

    key = sweep_key(args.param)
    values = parse_values(args.values)
    out = Path(args.out) if args.out else Path("outputs") / "sweep" / f"{args.benchmark}-{args.param}"
    items = [(f"{args.param}={v}", build_config(args, extra=[f"{key}={v}"]), out / f"{args.param}={v}") for v in values]
    summaries = run_many(items)
    plot_sensitivity(args.param, values, summaries, out / f"sensitivity_{args.param}.png")
    rows = [(label, s) for (label, _, _), s in zip(items, summaries)]
    table = write_combined(
        out, f"Sensitivity to {args.param} ({key}) on {args.benchmark}", rows, args.param,
        extra_md=f"![sensitivity](sensitivity_{args.param}.png)\n\n",
    )
    print(table)
    print(f"\nreport: {out / 'report.md'}\nplot: {out / f'sensitivity_{args.param}.png'}")
    return 0
