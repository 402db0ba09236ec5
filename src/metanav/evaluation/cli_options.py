"""Command-line options shared by ``metanav eval``, ``ablate`` and ``sweep``, and how they become a config.

Each flag is sugar for a config key (``--episodes 30`` ≡ ``eval.episodes=30``); trailing
``key=value`` overrides are applied after the flags, and everything goes through
:func:`metanav.config.load_config`, so an unknown preset, agent or key is an error naming it before
any episode runs.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from metanav.config import MetaNavConfig, load_config
from metanav.evaluation.harness import BENCHMARKS, EXECUTORS, check_eval_settings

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
}


def add_run_arguments(parser: argparse.ArgumentParser, agent: bool = True) -> None:
    """The options of a run (``agent=False`` for commands that choose agents themselves)."""
    parser.add_argument("--benchmark", choices=BENCHMARKS, default="goat", help="which benchmark (default goat)")
    if agent:
        parser.add_argument("--agent", default="metanav", metavar="CONFIG",
                            help="agent variant from configs/agents (default metanav)")
    parser.add_argument("--preset", default="fast", help="fast (embedded default, 320² views) or paper (1280², the paper's settings)")
    parser.add_argument("--reasoning", choices=("offline", "openai"), default=None,
                        help="reasoning backend (default offline; openai reads OPENAI_BASE_URL / OPENAI_API_KEY)")
    parser.add_argument("--model", default=None, help="model name for the openai backend (default gpt-4o)")
    parser.add_argument("--perception", choices=("gt", "yolo-world-sam"), default=None, help="perception backend (default gt)")
    parser.add_argument("--episodes", type=int, default=None, metavar="N", help="number of episodes")
    parser.add_argument("--seed", type=int, default=None, metavar="S", help="seed of the embedded episodes and of each episode's RNGs")
    parser.add_argument("--workers", type=int, default=None, metavar="W", help="parallel episode workers")
    parser.add_argument("--executor", choices=EXECUTORS, default=None, help="local process pool (default) or ray")
    parser.add_argument("--data", default=None, metavar="PATH",
                        help="real benchmark files (GOAT content file/split folder, OVON split file, A-EQA questions); "
                        "runs on habitat-sim. Without it: the embedded benchmark")
    parser.add_argument("--env", choices=("auto", "embedded", "habitat"), default=None,
                        help="environment (default auto: embedded without --data, habitat with it)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--allow-offline-fallback", action="store_true",
                        help="go on when the model endpoint fails its preflight: every call then falls back")
    parser.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides, e.g. planner.alpha=0.5")


def flag_overrides(args: argparse.Namespace) -> list[str]:
    out = []
    for attr, key in FLAG_KEYS.items():
        value = getattr(args, attr, None)
        if value is not None:
            if attr == "data":
                value = str(Path(value).expanduser().resolve())
            out.append(f"{key}={value}")
    if getattr(args, "no_progress", False):
        out.append("eval.progress=false")
    if getattr(args, "allow_offline_fallback", False):
        out.append("reasoning.allow_offline_fallback=true")
    return out


def build_config(args: argparse.Namespace, agent: str | None = None, extra: Sequence[str] = ()) -> MetaNavConfig:
    """The resolved config of a run: preset, agent variant, flags, then key=value overrides."""
    name = agent if agent is not None else getattr(args, "agent", "metanav")
    config = load_config(args.preset, name, [*flag_overrides(args), *args.overrides, *extra])
    check_eval_settings(config)
    return config


def default_out(kind: str, args: argparse.Namespace, name: str) -> Path:
    """``outputs/<kind>/<benchmark>-<name>``: a stable default, so re-running resumes."""
    return Path("outputs") / kind / f"{args.benchmark}-{name}"
