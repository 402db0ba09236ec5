"""Command-line options shared by ``metanav eval``, ``ablate`` and ``sweep``, and how they become a config.

Each flag is sugar for a config key (``--episodes 30`` ≡ ``eval.episodes=30``); trailing
``key=value`` overrides are applied after the flags, and everything goes through
:func:`metanav.config.load_config`, so an unknown preset, agent or key is an error naming it before
any episode runs.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

from metanav.config import ConfigError, MetaNavConfig, available, load_config
from metanav.evaluation.config import EvalConfig
from metanav.evaluation.run.harness import BENCHMARKS, EXECUTORS, check_eval_settings
from metanav.evaluation.run.rundir import EPISODES_FILE, read_finished
from metanav.evaluation.wording import plural
from metanav.perception.config import PerceptionConfig
from metanav.reasoning.config import ReasoningConfig

# flag attribute -> config key
FLAG_KEYS = {
    "benchmark": "eval.benchmark",
    "reasoning": "reasoning.backend",
    "model": "reasoning.model",
    "perception": "perception.backend",
    "episodes": "eval.episodes",
    "seed": "eval.seed",
    "workers": "eval.workers",
    "executor": "eval.executor",
    "data": "eval.data",
    "env": "eval.env",
    "episode_ids": "eval.episode_ids",
}


def add_run_arguments(parser: argparse.ArgumentParser, agent: bool = True) -> None:
    """The options of a run (``agent=False`` for commands that choose agents themselves).

    Flags left out take the value of the preset and agent (the defaults shown are those of the
    ``fast`` preset); ``--print-config`` shows what a command line resolves to.
    """
    e, r, p = EvalConfig(), ReasoningConfig(), PerceptionConfig()
    parser.add_argument("--benchmark", choices=BENCHMARKS, default="goat", help="which benchmark (default: goat)")
    if agent:
        parser.add_argument("--agent", default="metanav", metavar="NAME",
                            help=f"agent variant, one of: {', '.join(available('agents'))} (default: metanav)")
    parser.add_argument("--preset", default="fast", metavar="NAME",
                        help=f"settings preset, one of: {', '.join(available('presets'))}; fast = embedded default "
                        "with 320² views, paper = the paper's 1280² settings (default: fast)")
    parser.add_argument("--reasoning", choices=("offline", "openai"), default=None,
                        help=f"reasoning backend; openai reads OPENAI_BASE_URL / OPENAI_API_KEY (default: {r.backend})")
    parser.add_argument("--model", default=None, metavar="NAME", help=f"model name for the openai backend (default: {r.model})")
    parser.add_argument("--perception", choices=("gt", "yolo-world-sam"), default=None,
                        help=f"perception backend (default: {p.backend})")
    parser.add_argument("--episodes", type=int, default=None, metavar="N",
                        help=f"number of episodes; more on a finished folder appends to it (default: {e.episodes})")
    parser.add_argument("--seed", type=int, default=None, metavar="S",
                        help=f"seed of the embedded episodes and of each episode's RNGs (default: {e.seed})")
    parser.add_argument("--workers", type=int, default=None, metavar="W",
                        help=f"parallel episode workers; results do not depend on it (default: {e.workers})")
    parser.add_argument("--executor", choices=EXECUTORS, default=None,
                        help=f"local process pool or a Ray cluster (default: {e.executor})")
    parser.add_argument("--data", default=None, metavar="PATH",
                        help="real benchmark files (GOAT content file/split folder, OVON split file, A-EQA questions); "
                        "runs on habitat-sim (default: none, the embedded benchmark)")
    parser.add_argument("--episode-ids", default=None, metavar="ID[,ID...]",
                        help="run only these episodes, by episode id or scene|id key (as in a run's episodes.csv), "
                        "found among the first --episodes; each replays exactly as in the full run (default: all)")
    parser.add_argument("--env", choices=("auto", "embedded", "habitat"), default=None,
                        help=f"environment; auto = embedded without --data, habitat with it (default: {e.env})")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress (a bar on a terminal; plain lines at a bounded rate in a log file)")
    parser.add_argument("--quiet", action="store_true",
                        help="print only results, warnings and errors: no progress of any kind")
    parser.add_argument("--allow-offline-fallback", action="store_true",
                        help="go on when the model endpoint fails its preflight: every call then falls back")
    parser.add_argument("--print-config", action="store_true",
                        help="print the resolved config (YAML) and exit without running anything")
    parser.add_argument("--dry-run", action="store_true",
                        help="check flags, overrides, data, endpoints and the output folder, say what would run, and exit")
    parser.add_argument("overrides", nargs="*", metavar="key=value",
                        help="config overrides applied last, e.g. planner.alpha=0.5 agent.max_steps=30")


def flag_overrides(args: argparse.Namespace) -> list[str]:
    out = []
    for attr, key in FLAG_KEYS.items():
        value = getattr(args, attr, None)
        if value is not None:
            if attr == "data":
                value = str(Path(value).expanduser().resolve())
            elif attr == "episode_ids":
                value = json.dumps(value)  # quoted: ids hold '|', '/' and ',' and may look like numbers
            out.append(f"{key}={value}")
    if getattr(args, "no_progress", False) or getattr(args, "quiet", False):
        out.append("eval.progress=false")
    if getattr(args, "allow_offline_fallback", False):
        out.append("reasoning.allow_offline_fallback=true")
    return out


def build_config(args: argparse.Namespace, agent: str | None = None, extra: Sequence[str] = ()) -> MetaNavConfig:
    """The resolved config of a run: preset, agent variant, flags, then key=value overrides."""
    name = agent if agent is not None else getattr(args, "agent", "metanav")
    config = load_config(args.preset, name, [*flag_overrides(args), *args.overrides, *extra])
    check_config(config)
    return config


def check_config(config: MetaNavConfig) -> None:
    """Every check that needs no file and no episode: harness settings and the camera.

    Run before any folder is written, so a bad value (``sensor.width=-5``) leaves nothing behind.
    """
    from metanav.envs.config import check_sensor

    check_eval_settings(config)
    try:
        check_sensor(config.sensor)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc


def print_configs(items: Sequence[tuple[str, MetaNavConfig]]) -> None:
    """``--print-config``: each resolved config as a YAML document, headed by its label."""
    from metanav.config import to_yaml

    for i, (label, config) in enumerate(items):
        if len(items) > 1:
            print(("---\n" if i else "") + f"# {label}")
        print(to_yaml(config), end="")


def interrupted(folders: Sequence[Path]) -> KeyboardInterrupt:
    """The Ctrl-C the command line reports: how many episodes are saved where, and how to go on."""
    counts = [len(read_finished(Path(f) / EPISODES_FILE)[0]) for f in folders]
    where = str(folders[0]) if len(folders) == 1 else f"{len(folders)} run folders ({', '.join(map(str, folders))})"
    return KeyboardInterrupt(
        f"{plural(sum(counts), 'finished episode')} saved in {where}; run the same command to resume"
    )


def plan_or_run(items: Sequence[tuple[str, MetaNavConfig, Path]], dry_run: bool, quiet: bool = False) -> list[dict] | None:
    """The runs of an ablate / sweep: with ``--dry-run`` print what each would do and return None;
    else run them all (:func:`metanav.evaluation.run.experiments.run_many`) and return their summaries,
    turning Ctrl-C into the one line of :func:`interrupted`."""
    if dry_run:
        from metanav.evaluation.run.plan import plan_runs

        for plan in plan_runs(items):
            print(plan.describe())
        return None
    from metanav.evaluation.run.experiments import run_many

    try:
        return run_many(items, announce=not quiet)
    except KeyboardInterrupt:
        raise interrupted([folder for _, _, folder in items]) from None


def default_out(kind: str, args: argparse.Namespace, name: str) -> Path:
    """``outputs/<kind>/<benchmark>-<name>``: a stable default, so re-running resumes."""
    return Path("outputs") / kind / f"{args.benchmark}-{name}"
