"""``metanav export-scene``: write an embedded house as a GLB mesh for any 3D viewer."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "export-scene"
HELP = "export an embedded house (seed) as a coloured triangle mesh (.glb, .ply or .obj via trimesh)"
EXAMPLE = "metanav export-scene --seed 3 --no-ceiling --out house-3.glb"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="house seed (default: 0)")
    parser.add_argument("--out", required=True, metavar="FILE", help="output file; its suffix picks the format, e.g. house.glb (required)")
    parser.add_argument("--preset", default="fast", metavar="NAME", help="config preset; its sim.* settings shape the house (default: fast)")
    parser.add_argument("--no-ceiling", action="store_true", help="leave the ceiling out (to look inside from above)")
    parser.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides, e.g. sim.max_rooms=6")


def run(args: argparse.Namespace) -> int:
    from metanav.config import load_config
    from metanav.envs.embedded import export_scene

    if args.seed < 0:
        raise ValueError(f"--seed must be non-negative, got {args.seed}")
    config = load_config(args.preset, overrides=args.overrides)
    path, n = export_scene(args.seed, config.sim, Path(args.out), ceiling=not args.no_ceiling)
    print(f"wrote {path} ({n} triangles)")
    return 0
