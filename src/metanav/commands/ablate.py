"""``metanav ablate``: the paper's Table 5 in one run (every ablation on the same episodes)."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "ablate"
HELP = "run the paper's ablations (Table 5) on the same episodes and print the table with CIs"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from metanav.evaluation.cli_options import add_run_arguments
    from metanav.evaluation.experiments import ABLATION_VARIANTS

    add_run_arguments(parser, agent=False)
    parser.add_argument("--variants", default=",".join(ABLATION_VARIANTS), metavar="A,B,…",
                        help="agent variants to run (default: the paper's six)")
    parser.add_argument("--out", default=None, metavar="DIR", help="folder (default outputs/ablate/<benchmark>); one sub-folder per variant")


def run(args: argparse.Namespace) -> int:
    from metanav.evaluation.cli_options import build_config
    from metanav.evaluation.experiments import ABLATION_VARIANTS, parse_values, run_many, write_combined

    variants = parse_values(args.variants)
    out = Path(args.out) if args.out else Path("outputs") / "ablate" / args.benchmark
    items = [(v, build_config(args, agent=v), out / v) for v in variants]
    summaries = run_many(items)
    rows = [(ABLATION_VARIANTS.get(v, v), s) for v, s in zip(variants, summaries)]
    table = write_combined(out, f"Ablation on {args.benchmark} ({args.preset} preset)", rows, "architecture variant")
    print(table)
    print(f"\nreport: {out / 'report.md'}")
    return 0
