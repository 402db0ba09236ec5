"""``--dry-run``: every check a run makes before its first episode, and a sentence of what would run.

The checks are the run's own: :func:`metanav.evaluation.run.harness.preflight_runs`, which
``run_evaluation`` and ``run_many`` call before they write anything — the settings, the output
folder, the episodes (the data files are read, or the embedded episodes generated in memory) and
what the workers build (the factory's ``preflight``: vocabulary, environment, perception files,
reasoning endpoint, agent settings). A dry run writes nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from metanav.config import MetaNavConfig
from metanav.evaluation.run import harness, rundir
from metanav.evaluation.run.harness import Factory, env_kind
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
    """Check every (label, config, folder) as the runs would (:func:`harness.preflight_runs`, the very
    function the runs call), without writing; the episodes of the first config are shared, as
    :func:`metanav.evaluation.run.experiments.run_many` shares them."""
    episode_list = harness.preflight_runs([(config, out) for _, config, out in items], episodes=episodes, factory=factory)
    plans = []
    for label, config, out in items:
        chosen = [ep for _, ep in harness.select_episodes(config, episode_list)]
        keys = {episode_key(ep) for ep in chosen}
        done = rundir.read_finished(Path(out) / rundir.EPISODES_FILE)[0]
        plans.append(RunPlan(label, config, Path(out), len(chosen), len(keys & set(done))))
    return plans
