"""``metanav demo``: one GOAT-style episode of MetaNav on a generated house, with pictures.

The newcomer's first command (``make demo``): it generates an embedded house, runs the offline
MetaNav agent (real spatial memory, MiniLM scoring, reflection) on a short GOAT-style episode through
the same harness as ``metanav eval``, prints what happened subtask by subtask, and writes

* ``<out>/scene/``: the house's true top-down map and RGB / depth / instance views
  (:func:`metanav.envs.embedded.write_scene_pictures`);
* ``<out>/run/``: the run folder (``report.md``, ``summary.json``, ``episodes.jsonl``) with the
  episode's top-down map (trajectory, frontiers, objects, goals, reflections, Avoid/Try) and its GIF.

Re-running with the same ``--out`` reuses the finished episode instead of running it again.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

NAME = "demo"
HELP = "run MetaNav on one GOAT-style episode in a generated house (offline) and write its pictures"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="outputs/demo", help="folder for the pictures and the run (created if missing)")
    parser.add_argument("--seed", type=int, default=0, help="episode seed (same seed, same house and goals)")
    parser.add_argument("--preset", default="fast", help="config preset: fast (320² views) or paper (1280²)")
    parser.add_argument("--agent", default="metanav", metavar="CONFIG", help="agent variant (default metanav)")
    parser.add_argument("--subtasks", type=int, default=3, help="goals in the episode (GOAT-Bench has 5-10; default 3 keeps the demo short)")
    parser.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides, e.g. agent.max_steps=30")


def _house_seed(scene_id: str) -> int | None:
    match = re.search(r"seed-(\d+)", scene_id)
    return int(match.group(1)) if match else None


def _print_result(summary: dict, records: list, out: Path, scene_files: list[Path]) -> None:
    print(f"\nMetaNav on {records[0].scene_id}, episode {records[0].episode_id} ({len(records)} goals):")
    for r in records:
        mark = "reached" if r.success else "missed "
        print(
            f"  {r.subtask_index + 1}. [{r.goal_type:11s}] {mark}  {r.instruction[:60]!r:64s} "
            f"{r.steps:3d} steps, {r.path_length_m:5.1f} m walked, shortest {r.shortest_path_m or 0:5.1f} m, "
            f"end {r.distance_to_goal_m or 0:4.1f} m from the goal"
        )
    calls = summary["calls_per_episode"]
    kinds = ", ".join(f"{k} {v:.0f}" for k, v in calls.items() if k != "total" and v)
    print(
        f"\nSR {100 * summary['success_rate']:.1f}%  SPL {100 * summary['spl']:.1f}%  ·  model calls {calls['total']:.0f} ({kinds})"
        f"  ·  {summary['timing']['wall_s_per_episode']:.0f} s"
    )
    run = out / "run"
    pics = sorted((run / "pictures").glob("*_map.png")) + sorted((run / "pictures").glob("*.gif"))
    print("\npictures:")
    for p in pics:
        print(f"  {p}")
    for p in scene_files:
        print(f"  {p}")
    print(f"report: {run / 'report.md'}")


def run(args: argparse.Namespace) -> int:
    from metanav.config import load_config
    from metanav.envs.embedded import write_scene_pictures
    from metanav.evaluation.harness import check_eval_settings, load_episodes, run_evaluation
    from metanav.evaluation.rundir import EPISODES_FILE, load_finished

    if args.seed < 0:
        raise ValueError(f"--seed must be non-negative, got {args.seed}")
    if args.subtasks < 1:
        raise ValueError(f"--subtasks must be at least 1, got {args.subtasks}")
    out = Path(args.out)
    fixed = [
        "eval.benchmark=goat", "eval.episodes=1", f"eval.seed={args.seed}", "eval.videos=1", "eval.pictures=1",
        f"sim.goat_min_subtasks={args.subtasks}", f"sim.goat_max_subtasks={args.subtasks}",
    ]
    config = load_config(args.preset, args.agent, [*fixed, *args.overrides])
    check_eval_settings(config)
    episodes = load_episodes(config)
    house = _house_seed(episodes[0].scene_id)
    scene_files = write_scene_pictures(out / "scene", house, config) if house is not None else []
    print(f"house {episodes[0].scene_id}: {len(episodes[0].subtasks)} goals, ≤ {config.agent.max_steps} steps each; running MetaNav (offline) …")
    summary = run_evaluation(config, out / "run", episodes=episodes, label=args.agent)
    records = next(iter(load_finished(out / "run" / EPISODES_FILE).values()))
    _print_result(summary, records, out, scene_files)
    return 0
