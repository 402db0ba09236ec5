"""``metanav ablate``: the paper's Table 5 in one run (every ablation on the same episodes)."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "ablate"
HELP = "run the paper's ablations (Table 5) on the same episodes and print the table with CIs"
EXAMPLE = "metanav ablate --episodes 30 --variants metanav,no-reflection --out outputs/ablate/dev"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from metanav.commands.options import add_run_arguments
    from metanav.evaluation.run.experiments import ABLATION_VARIANTS

    add_run_arguments(parser, agent=False)
    parser.add_argument("--variants", default=",".join(ABLATION_VARIANTS), metavar="A,B,…",
                        help=f"comma-separated agent variants (default: the paper's six, {','.join(ABLATION_VARIANTS)})")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="folder with one run sub-folder per variant and the combined report (default: outputs/ablate/<benchmark>)")


def run(args: argparse.Namespace) -> int:
    from metanav.commands.options import build_config, plan_or_run, print_configs
    from metanav.evaluation.run.experiments import (
        ABLATION_VARIANTS,
        check_combined_dir,
        parse_values,
        write_combined,
    )

    variants = parse_values(args.variants)
    configs = [build_config(args, agent=v) for v in variants]
    benchmark = str(configs[0].eval.benchmark)
    out = Path(args.out) if args.out else Path("outputs") / "ablate" / benchmark
    items = [(v, config, out / v) for v, config in zip(variants, configs)]
    if args.print_config:
        print_configs([(label, config) for label, config, _ in items])
        return 0
    labels = [ABLATION_VARIANTS.get(v, v) for v in variants]
    check_combined_dir(out, "ablate", labels)
    summaries = plan_or_run(items, args.dry_run, args.quiet)
    if summaries is None:
        return 0
    rows = list(zip(labels, summaries))
    table = write_combined(out, f"Ablation on {benchmark} ({configs[0].preset} preset)", rows, "architecture variant",
                           kind="ablate")
    print(table)
    from metanav.evaluation.scoring.paired import report_paired

    print("\n" + report_paired(out, [(label, folder) for (label, _), (_, _, folder) in zip(rows, items)]))
    print(f"report: {out / 'report.md'}")
    return 0
