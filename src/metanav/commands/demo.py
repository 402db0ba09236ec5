"""``metanav demo``: generate one embedded house and write what a robot would see in it.

First version (team SIM): the top-down map and RGB / depth / instance views of
:func:`metanav.sim.demo_pictures.write_scene_pictures`. Team EVAL extends it to run a full MetaNav
episode; the pictures stay part of it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "demo"
HELP = "generate an embedded house and write its top-down map and camera views (PNG) to --out"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="outputs/demo", help="folder for the pictures (created if missing)")
    parser.add_argument("--seed", type=int, default=0, help="house seed (same seed, same house)")
    parser.add_argument("--preset", default="fast", help="config preset: fast (320² views) or paper (1280²)")
    parser.add_argument("overrides", nargs="*", help="config overrides key=value, e.g. sensor.width=640")


def run(args: argparse.Namespace) -> int:
    from metanav.config import load_config
    from metanav.sim.demo_pictures import write_scene_pictures

    if args.seed < 0:
        raise ValueError(f"--seed must be non-negative, got {args.seed}")
    config = load_config(args.preset, overrides=args.overrides)
    files = write_scene_pictures(Path(args.out), args.seed, config)
    print(f"wrote {len(files)} pictures of house embedded/seed-{args.seed:05d} to {Path(args.out).resolve()}:")
    for f in files:
        print(f"  {f}")
    return 0
