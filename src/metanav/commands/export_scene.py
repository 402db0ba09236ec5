"""``metanav export-scene``: write an embedded house as a GLB mesh for any 3D viewer."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "export-scene"
HELP = "export an embedded house (seed) as a coloured triangle mesh (.glb, .ply or .obj via trimesh)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, help="house seed")
    parser.add_argument("--out", required=True, help="output file, e.g. house.glb")
    parser.add_argument("--preset", default="fast", help="config preset (its sim.* settings shape the house)")
    parser.add_argument("--no-ceiling", action="store_true", help="leave the ceiling out (to look inside from above)")
    parser.add_argument("overrides", nargs="*", help="config overrides key=value, e.g. sim.max_rooms=6")


def run(args: argparse.Namespace) -> int:
    from metanav.config import load_config
    from metanav.envs.embedded import export_scene

    if args.seed < 0:
        raise ValueError(f"--seed must be non-negative, got {args.seed}")
    config = load_config(args.preset, overrides=args.overrides)
    path, n = export_scene(args.seed, config.sim, Path(args.out), ceiling=not args.no_ceiling)
    print(f"wrote {path} ({n} triangles)")
    return 0
