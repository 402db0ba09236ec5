"""``metanav export-scene``: write an embedded house as a GLB mesh for any 3D viewer.

The house is named by its seed (``--seed``) or by the scene id an episode ran in (``--scene
embedded/seed-05000003``, as ``episodes.csv`` and ``episodes.jsonl`` show it), so nobody works the
seed out by hand. An existing file is kept unless ``--force``: the export is cheap to redo, a file
someone edited is not.
"""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "export-scene"
HELP = "export an embedded house (seed or scene id) as a coloured triangle mesh (.glb, .ply or .obj via trimesh)"
EXAMPLE = "metanav export-scene --scene embedded/seed-00003 --no-ceiling --out house-3.glb"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--seed", type=int, default=None, metavar="S", help="house seed (default: 0)")
    which.add_argument("--scene", default=None, metavar="ID",
                       help="scene id of an embedded episode, e.g. embedded/seed-00003 (the scene_id column of a "
                       "run's episodes.csv; its house_seed column is the --seed)")
    parser.add_argument("--out", required=True, metavar="FILE", help="output file; its suffix picks the format, e.g. house.glb (required)")
    parser.add_argument("--force", action="store_true", help="overwrite --out if it exists (default: refuse)")
    parser.add_argument("--preset", default="fast", metavar="NAME", help="config preset; its sim.* settings shape the house (default: fast)")
    parser.add_argument("--no-ceiling", action="store_true", help="leave the ceiling out (to look inside from above)")
    parser.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides, e.g. sim.max_rooms=6")


def house_seed(args: argparse.Namespace) -> int:
    """The seed ``--seed`` or ``--scene`` names (0 when neither)."""
    from metanav.envs.embedded import house_seed as seed_of_scene

    if args.scene is not None:
        seed = seed_of_scene(args.scene)
        if seed is None:
            raise ValueError(f"not an embedded scene id: {args.scene!r} (expected 'embedded/seed-<digits>')")
        return seed
    seed = 0 if args.seed is None else args.seed
    if seed < 0:
        raise ValueError(f"--seed must be non-negative, got {seed}")
    return seed


def run(args: argparse.Namespace) -> int:
    from metanav.config import load_config
    from metanav.envs.embedded import export_scene

    seed = house_seed(args)
    out = Path(args.out)
    if out.exists() and not args.force:
        raise ValueError(f"{out} exists; pass --force to overwrite it or choose another --out")
    config = load_config(args.preset, overrides=args.overrides)
    path, n = export_scene(seed, config.sim, out, ceiling=not args.no_ceiling)
    print(f"wrote {path} ({n} triangles, house seed {seed})")
    return 0
