"""``metanav demo``: one GOAT-style episode of MetaNav on a generated house, with pictures.

The newcomer's first command (``make demo``): it generates an embedded house, runs the offline
MetaNav agent (real spatial memory, MiniLM scoring, reflection) on a short GOAT-style episode through
the same harness as ``metanav eval``, prints what happened subtask by subtask, and writes

* ``<out>/scene/``: the house's true top-down map and RGB / depth / instance views
  (:func:`metanav.envs.embedded.write_scene_pictures`);
* ``<out>/run/``: the run folder (``report.md``, ``summary.json``, ``episodes.jsonl``) with the
  episode's top-down map (trajectory, frontiers, objects, goals, reflections, Avoid/Try) and its GIF.

Re-running with the same ``--out`` reuses the finished episode instead of running it again; a
``--out`` that holds another demo's finished episode (another seed, say) is refused before anything
in it is written.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from metanav.evaluation.wording import plural

if TYPE_CHECKING:
    from metanav.config import MetaNavConfig

NAME = "demo"
HELP = "run MetaNav on one GOAT-style episode in a generated house (offline) and write its pictures"
EXAMPLE = "metanav demo --seed 3 --subtasks 5 --out outputs/demo-3"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="outputs/demo", metavar="DIR",
                        help="folder for the pictures and the run, created if missing (default: outputs/demo)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="episode seed: same seed, same house and goals (default: 0)")
    parser.add_argument("--preset", default="fast", metavar="NAME", help="config preset: fast (320² views) or paper (1280²) (default: fast)")
    parser.add_argument("--agent", default="metanav", metavar="NAME", help="agent variant (default: metanav)")
    parser.add_argument("--subtasks", type=int, default=3, metavar="N",
                        help="goals in the episode; GOAT-Bench has 5-10, 3 keeps the demo short (default: 3)")
    parser.add_argument("--print-config", action="store_true", help="print the resolved config (YAML) and exit")
    parser.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides applied last, e.g. agent.max_steps=30")


def _print_result(summary: dict, records: list, out: Path, scene_files: list[Path]) -> None:
    print(f"\nMetaNav on {records[0].scene_id}, episode {records[0].episode_id} ({plural(len(records), 'goal')}):")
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
    print(f"run page: {run / 'report.html'} (open it in a browser: every subtask with its map and decisions)")


def demo_config(preset: str, agent: str, seed: int, subtasks: int, overrides: Sequence[str] = ()) -> MetaNavConfig:
    """The demo's config: one GOAT episode of ``subtasks`` goals from ``seed``, with its pictures."""
    from metanav.commands.options import check_config
    from metanav.config import load_config

    fixed = [
        "eval.benchmark=goat", "eval.episodes=1", f"eval.seed={seed}", "eval.videos=1", "eval.pictures=1",
        f"sim.goat_min_subtasks={subtasks}", f"sim.goat_max_subtasks={subtasks}",
    ]
    config = load_config(preset, agent, [*fixed, *overrides])
    check_config(config)
    return config


def run(args: argparse.Namespace) -> int:
    from metanav.commands.options import interrupted, print_configs
    from metanav.envs.embedded import house_seed, write_scene_pictures
    from metanav.evaluation.run.harness import load_episodes, run_evaluation
    from metanav.evaluation.run.optional_outputs import OutputGuard
    from metanav.evaluation.run.rundir import EPISODES_FILE, check_out_path, check_run_dir, load_finished

    if args.seed < 0:
        raise ValueError(f"--seed must be non-negative, got {args.seed}")
    if args.subtasks < 1:
        raise ValueError(f"--subtasks must be at least 1, got {args.subtasks}")
    out = Path(args.out)
    config = demo_config(args.preset, args.agent, args.seed, args.subtasks, args.overrides)
    if args.print_config:
        print_configs([(args.agent, config)])
        return 0
    # Every check before the first write: the scene pictures of another seed's finished demo stay.
    check_out_path(out)
    check_run_dir(out / "run", config)
    episodes = load_episodes(config)
    house = house_seed(episodes[0].scene_id)
    # the house's pictures are optional: one that fails is a warning line, the episode still runs
    scene_files = (OutputGuard().attempt("scene pictures", write_scene_pictures, out / "scene", house, config)
                   if house is not None else None) or []
    print(f"house {episodes[0].scene_id}: {plural(len(episodes[0].subtasks), 'goal')}, ≤ {config.agent.max_steps} steps each; running MetaNav (offline) …")
    try:
        summary = run_evaluation(config, out / "run", episodes=episodes, label=args.agent)
    except KeyboardInterrupt:
        raise interrupted([out / "run"]) from None
    records = next(iter(load_finished(out / "run" / EPISODES_FILE).values()))
    _print_result(summary, records, out, scene_files)
    return 0
