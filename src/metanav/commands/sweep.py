"""``metanav sweep --param replan_interval --values 1,2,3,4,5``: sensitivity curves (Figures 5–6)."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "sweep"
HELP = "sweep one setting over values on the same episodes (paper Figures 5-6) and plot the curves"
EXAMPLE = "metanav sweep --param replan_interval --values 1,2,3,4,5 --episodes 30"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from metanav.commands.options import add_run_arguments
    from metanav.evaluation.run.experiments import SWEEP_PARAMS

    add_run_arguments(parser)
    parser.add_argument("--param", required=True, metavar="NAME",
                        help=f"the setting to vary: {', '.join(SWEEP_PARAMS)}, or any config key such as planner.sigma_m (required)")
    parser.add_argument("--values", required=True, metavar="V1,V2,…", help="comma-separated values (required)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="folder with one run sub-folder per value and the combined report (default: outputs/sweep/<benchmark>-<param>)")


def run(args: argparse.Namespace) -> int:
    from metanav.commands.options import build_config, plan_or_run, print_configs
    from metanav.evaluation.run.experiments import (
        check_combined_dir,
        parse_values,
        sweep_key,
        write_combined,
    )

    key = sweep_key(args.param)
    values = parse_values(args.values)
    from metanav.evaluation.scoring.seeds import refuse_tuning_on_report_seeds

    source = f"--param {args.param}"
    base = build_config(args, extra=[f"{key}={values[0]}"], extra_source=source)
    refuse_tuning_on_report_seeds(base, "sweep")
    benchmark = str(base.eval.benchmark)
    out = Path(args.out) if args.out else Path("outputs") / "sweep" / f"{benchmark}-{args.param}"
    items = [(f"{args.param}={v}", build_config(args, extra=[f"{key}={v}"], extra_source=source), out / f"{args.param}={v}")
             for v in values]
    if args.print_config:
        print_configs([(label, config) for label, config, _ in items])
        return 0
    kind = f"sweep:{key}"
    check_combined_dir(out, kind, [label for label, _, _ in items])
    from metanav.viz.plots import plot_sensitivity

    summaries = plan_or_run(items, args.dry_run, args.quiet)
    if summaries is None:
        return 0
    plot_sensitivity(args.param, values, summaries, out / f"sensitivity_{args.param}.png")
    rows = [(label, s) for (label, _, _), s in zip(items, summaries)]
    table = write_combined(
        out, f"Sensitivity to {args.param} ({key}) on {benchmark}", rows, args.param,
        extra_md=f"![sensitivity](sensitivity_{args.param}.png)\n\n", kind=kind,
    )
    print(table)
    from metanav.evaluation.scoring.paired import report_paired

    print("\n" + report_paired(out, [(label, folder) for (label, _), (_, _, folder) in zip(rows, items)], args.param))
    print(f"report: {out / 'report.md'}\nplot: {out / f'sensitivity_{args.param}.png'}")
    return 0
