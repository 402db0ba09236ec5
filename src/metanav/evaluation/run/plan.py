"""``--dry-run``: every check a run makes before its first episode, and a sentence of what would run.

It validates the flags and overrides (already done when the config was built), the output folder
(:func:`metanav.evaluation.run.rundir.check_run_dir`), the episodes (the data files are read, or the
embedded episodes generated in memory) and the environment and endpoints (the factory's
``preflight``), and writes nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from metanav.config import MetaNavConfig
from metanav.evaluation.run import rundir
from metanav.evaluation.run.harness import DefaultFactory, Factory, env_kind, load_episodes, select_episodes
from metanav.evaluation.run.runner import episode_key
from metanav.evaluation.wording import plural
from metanav.types import Episode


@dataclass
class RunPlan:
    """What one run would do: how many episodes, how many of them its folder already holds."""

    label: str
    config: MetaNavConfig
    out: Path
    episodes: int
    finished: int  # of these episodes, already finished in ``out``

    def describe(self) -> str:
        c = self.config
        todo = self.episodes - self.finished
        if not self.finished:
            state = "a new run"
        elif todo:
            state = f"resumes or grows a run with {self.finished} finished"
        else:
            state = "everything is finished; only the report would be rewritten"
        source = c.eval.data or f"embedded, seed {c.eval.seed}"
        return (
            f"{self.label}: would run {plural(todo, 'episode')} of {self.episodes} on {c.eval.benchmark} ({source}) "
            f"into {self.out} ({state}); agent {c.agent.name}, preset {c.preset}, reasoning {c.reasoning.backend}"
            f"{' ' + c.reasoning.model if c.reasoning.backend != 'offline' else ''}, perception {c.perception.backend}, "
            f"{env_kind(c)} env, {plural(int(c.eval.workers), 'worker')} ({c.eval.executor})"
        )


def plan_runs(
    items: Sequence[tuple[str, MetaNavConfig, Path]],
    *,
    episodes: Sequence[Episode] | None = None,
    factory: Factory | None = None,
) -> list[RunPlan]:
    """Check every (label, config, folder) as the runs would, without writing; the episodes of the
    first config are shared, as :func:`metanav.evaluation.run.experiments.run_many` shares them."""
    for _, config, out in items:
        rundir.check_run_dir(out, config)
    episode_list = list(episodes) if episodes is not None else load_episodes(items[0][1])
    factory = factory or DefaultFactory()
    plans = []
    for label, config, out in items:
        chosen = [ep for _, ep in select_episodes(config, episode_list)]  # an unknown --episode-ids fails here
        keys = {episode_key(ep) for ep in chosen}
        preflight = getattr(factory, "preflight", None)
        if callable(preflight):
            preflight(config)
        done = rundir.read_finished(Path(out) / rundir.EPISODES_FILE)[0]
        plans.append(RunPlan(label, config, Path(out), len(chosen), len(keys & set(done))))
    return plans
