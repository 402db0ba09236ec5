"""The ``metanav`` command line: a thin dispatcher over ``metanav.commands``.

Each subcommand lives in its own module exposing ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``, so adding one never means editing another's code.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from metanav.config import ConfigError

# module names under metanav.commands, in the order ``metanav --help`` lists them
COMMAND_MODULES = ["demo", "eval", "ablate", "sweep", "compare", "dataset_info", "export_scene"]


def _load_commands() -> list:
    modules = []
    for name in COMMAND_MODULES:
        try:
            modules.append(importlib.import_module(f"metanav.commands.{name}"))
        except ModuleNotFoundError as exc:
            if exc.name != f"metanav.commands.{name}":
                raise
    return modules


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="metanav", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for module in _load_commands():
        cmd = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (ConfigError, FileNotFoundError, ValueError) as exc:
        print(f"metanav {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        # an optional extra (habitat-sim, ultralytics, ray) is missing: its message says how to get it
        print(f"metanav {args.command}: missing optional dependency: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
