"""Run every ``bench/bench_*.py`` script in turn (``make bench``); each prints its own figures and
compares against a reference measured in the same run. ``bench_step`` compares against a checkout
of commit 830f88e at ``/tmp/metanav-ref`` (``git worktree add /tmp/metanav-ref 830f88e``; without it
the script says so and prints this checkout's figures alone). ``python bench/run_all.py bench_step``
runs one script."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path


def main() -> int:
    scripts = sorted(Path(__file__).parent.glob("bench_*.py"))
    only = set(sys.argv[1:])
    for script in scripts:
        if only and script.stem not in only:
            continue
        print(f"\n===== {script.stem} =====", flush=True)
        sys.argv = [str(script)]  # each script with its own defaults, not run_all's arguments
        runpy.run_path(str(script), run_name="__main__")
    return 0


if __name__ == "__main__":
    sys.exit(main())
