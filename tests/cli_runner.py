"""Run the ``metanav`` command line inside a test and capture what it printed.

Importable by name from any test: tests/conftest.py puts this folder on ``sys.path``.
"""

from __future__ import annotations

import pytest

from metanav.cli import main


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``metanav ARGV``; argparse's own refusals (SystemExit) included."""
    try:
        rc = main(list(argv))
    except SystemExit as exc:  # argparse rejects choices itself
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return rc, out, err
