"""The ``metanav`` command line: a thin dispatcher over ``metanav.commands``.

Each subcommand lives in its own module exposing ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int`` (and optionally ``EXAMPLE``, a one-line example shown by ``--help``), so adding
one never means editing another's code: list its module in :data:`COMMAND_MODULES`.

Errors a person can read: bad input, an unusable ``--out`` folder, a full disk or Ctrl-C each end
with one line on stderr naming the problem and what to do, and a non-zero exit status; ``--debug``
shows the traceback instead.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import sys
import textwrap
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from types import ModuleType

from metanav.config import ConfigError

# module names under metanav.commands, in the order ``metanav --help`` lists them
COMMAND_MODULES = ["demo", "eval", "ablate", "sweep", "compare", "view", "dataset_info", "export_scene"]

DESCRIPTION = (
    "MetaNav: a training-free vision-language navigation agent (3D spatial memory, history-aware "
    "frontier planning, reflection) and the harness that evaluates it on GOAT-Bench, HM3D-OVON and "
    "A-EQA — in embedded, generated houses offline, or on the real benchmark files with habitat-sim."
)
EPILOG = (
    "start here:\n"
    "  metanav demo                      one episode in a generated house, with pictures\n"
    "  metanav eval --episodes 10        the embedded GOAT benchmark into outputs/eval/goat-metanav\n"
    "  metanav <command> --help          the options of a command, with their defaults\n"
)

# exit statuses
EXIT_BAD_INPUT = 2
EXIT_MISSING_EXTRA = 3
EXIT_OS_ERROR = 4
EXIT_INTERRUPTED = 130


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's and example's line breaks and wraps option help as usual."""


def package_version() -> str:
    try:
        return version("metanav")
    except PackageNotFoundError:  # running from a source tree that was never installed
        return "unknown"


def _version_text() -> str:
    from metanav.evaluation.run.version import code_fingerprint

    return f"metanav {package_version()} (code {code_fingerprint()}, Python {sys.version.split()[0]})"


class _VersionAction(argparse.Action):
    """``--version``: computed only when asked (the code fingerprint reads the sources)."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS, **kwargs: object) -> None:
        super().__init__(option_strings, dest=dest, nargs=0, default=argparse.SUPPRESS,
                         help="print the version and the code fingerprint, then exit")

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        print(_version_text())
        parser.exit()


def _load_commands() -> list[ModuleType]:
    modules = []
    for name in COMMAND_MODULES:
        try:
            modules.append(importlib.import_module(f"metanav.commands.{name}"))
        except ModuleNotFoundError as exc:
            if exc.name != f"metanav.commands.{name}":
                raise
    return modules


def _add_debug(parser: argparse.ArgumentParser, default: object) -> None:
    parser.add_argument("--debug", action="store_true", default=default,
                        help="show the full traceback of an error instead of one line")


def build_parser() -> argparse.ArgumentParser:
    # allow_abbrev=False everywhere: `--epi 3` is an error, not --episodes (a later flag could make it ambiguous)
    parser = argparse.ArgumentParser(
        prog="metanav", description=textwrap.fill(DESCRIPTION, 100), epilog=EPILOG, formatter_class=HelpFormatter,
        allow_abbrev=False,
    )
    parser.add_argument("--version", action=_VersionAction)
    _add_debug(parser, False)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in _load_commands():
        example = getattr(module, "EXAMPLE", None)
        cmd = sub.add_parser(
            module.NAME, help=module.HELP, description=module.HELP[:1].upper() + module.HELP[1:] + ".",
            epilog=f"example:\n  {example}" if example else None, formatter_class=HelpFormatter, allow_abbrev=False,
        )
        module.add_arguments(cmd)
        _add_debug(cmd, argparse.SUPPRESS)  # `metanav eval --debug` works too, without undoing `metanav --debug eval`
        cmd.set_defaults(_run=module.run)
    return parser


def describe_os_error(exc: OSError) -> str:
    """One line for a failed file operation: the path, what went wrong, what to do."""
    path = exc.filename if exc.filename is not None else "a file"
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return (f"no space left on the device while writing {path}: free some space or give another --out; "
                "finished episodes are kept and the same command resumes")
    if exc.errno == errno.EROFS:
        return f"cannot write {path}: the file system is read-only; choose a folder you can write to with --out"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return f"cannot write {path}: permission denied; choose a folder you can write to with --out"
    if exc.errno == errno.ENOTDIR:
        return f"{path}: a part of this path is a file, not a folder; choose another path"
    if exc.errno == errno.EISDIR:
        return f"{path} is a folder where a file was expected; choose another path"
    if exc.errno == errno.ENOENT and exc.strerror:
        return f"{path} does not exist"
    reason = exc.strerror or str(exc)
    return f"{reason}: {path}"


def parse_command_line(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse ``argv``, taking ``key=value`` overrides wherever they stand: argparse alone refuses one
    that follows an option (``eval --out X agent.max_steps=30``) as an unrecognized argument."""
    args, extra = parser.parse_known_args(argv)
    stray = [a for a in extra if a.startswith("-") or "=" not in a or not hasattr(args, "overrides")]
    if stray:
        parser.error(f"unrecognized arguments: {' '.join(stray)}")
    if extra:
        args.overrides = [*args.overrides, *extra]
    return args


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parse_command_line(parser, argv)
    prefix = f"metanav {args.command}"
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt as exc:
        if args.debug:
            raise
        detail = str(exc) or "stopped before anything was saved"
        print(f"\n{prefix}: interrupted: {detail}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ImportError as exc:
        if args.debug:
            raise
        # an optional extra (habitat-sim, ultralytics, ray) is missing: its message says how to get it
        print(f"{prefix}: missing optional dependency: {exc}", file=sys.stderr)
        return EXIT_MISSING_EXTRA
    except OSError as exc:
        if args.debug:
            raise
        if exc.errno is None:  # raised by our own code with a full message (e.g. "no summary.json")
            print(f"{prefix}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        print(f"{prefix}: error: {describe_os_error(exc)}", file=sys.stderr)
        return EXIT_OS_ERROR
    except (ConfigError, ValueError) as exc:
        if args.debug:
            raise
        print(f"{prefix}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
