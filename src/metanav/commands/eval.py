"""``metanav eval``: run one agent on one benchmark into a run folder (resumable)."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "eval"
HELP = "evaluate an agent on GOAT-Bench, HM3D-OVON or A-EQA (embedded, or real files with --data)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from metanav.evaluation.cli_options import add_run_arguments

    add_run_arguments(parser)
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="run folder (default outputs/eval/<benchmark>-<agent>); re-running resumes it")


def run(args: argparse.Namespace) -> int:
    from metanav.evaluation.cli_options import build_config, default_out
    from metanav.evaluation.harness import run_evaluation
    from metanav.evaluation.report import comparison_table
    from metanav.evaluation.rundir import REPORT_FILE

    config = build_config(args)
    out = Path(args.out) if args.out else default_out("eval", args, args.agent)
    summary = run_evaluation(config, out, label=args.agent)
    print(comparison_table([(args.agent, summary)], first_header="agent"))
    print(f"\nreport: {out / REPORT_FILE}")
    return 0
