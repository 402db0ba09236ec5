"""Success protocols: when a navigation subtask counts as reached, per benchmark (docs/conventions.md).

Two conventions are in use for the same benchmarks, and a number means little without saying which:

* ``paper`` — 3D-Mem's and so the paper's: success when the geodesic distance from the subtask's
  *final position* to the nearest goal view point is below 1.0 m, whether or not the agent stopped
  (3D-Mem ``cfg/eval_goatbench.yaml``: ``success_distance: 1.0``; ``run_goatbench_evaluation.py``
  scores ``success_by_distance`` at the end position). Step budget: ``agent.max_steps`` per subtask.
* ``official`` — the benchmarks' own code. GOAT-Bench (``config/tasks/goat_stretch_hm3d.yaml``:
  ``GoatSuccess.success_distance: 0.25``; ``goat_bench/measurements/nav.py``: success only when
  ``subtask_stop`` was called within that distance of a view point). HM3D-OVON
  (``config/tasks/objectnav_stretch_hm3d.yaml``: ``max_episode_steps: 500``; its experiment configs,
  e.g. ``config/experiments/rnn_rl.yaml``: ``success_distance: 0.25``; habitat's ``Success`` needs
  STOP). A-EQA is scored by LLM-Match under both; its navigation numbers follow the GOAT rule.

Step budgets: GOAT-Bench's 5,000 discrete actions per *episode* (0.25 m / 30°) never bind at
``agent.max_steps`` ≤ 1 m steps per subtask, so GOAT keeps ``agent.max_steps`` under both protocols and
one trajectory is scored both ways. HM3D-OVON's limit is 500 steps per episode; ``official`` gives the
runner 500 of *our* steps (each ≤ ``sensor.max_step_m``), which is more movement than 500 discrete
actions — the budgets then differ, so an OVON run is scored only under its own protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

PROTOCOLS = ("paper", "official")


@dataclass(frozen=True)
class Protocol:
    """One benchmark's success rule under one convention.

    ``success_radius_m``: geodesic distance to the nearest goal view point below which the subtask
    is reached (metres); ``requires_stop``: only an explicit STOP / ANSWER counts; ``max_steps``:
    the runner's step budget per subtask (None: ``agent.max_steps``).
    """

    name: str
    benchmark: str
    success_radius_m: float
    requires_stop: bool
    max_steps: int | None = None

    def step_budget(self, agent_max_steps: int) -> int:
        return int(agent_max_steps if self.max_steps is None else self.max_steps)

    def success(self, distance_to_goal_m: float, stopped: bool) -> bool:
        """Strictly below the radius (``inf`` fails) and, where required, ended by the agent."""
        from metanav.evaluation.scoring.metrics import is_success

        return is_success(distance_to_goal_m, self.success_radius_m) and (stopped or not self.requires_stop)

    def describe(self) -> str:
        stop = "only an explicit STOP counts" if self.requires_stop else "final position scored, stopped or not"
        steps = "agent.max_steps" if self.max_steps is None else str(self.max_steps)
        return f"{self.name}: < {self.success_radius_m:g} m to a view point, {stop}, ≤ {steps} steps per subtask"


_OFFICIAL = {
    "goat": Protocol("official", "goat", 0.25, True),
    "ovon": Protocol("official", "ovon", 0.25, True, max_steps=500),
    "eqa": Protocol("official", "eqa", 0.25, True),
}


def check_protocol(name: str) -> str:
    """The name, or ``ValueError`` listing the choices."""
    if name not in PROTOCOLS:
        raise ValueError(f"unknown eval.protocol {name!r}; choose one of: {', '.join(PROTOCOLS)}")
    return name


def protocol_for(name: str, benchmark: str, radius_override_m: float | None = None) -> Protocol:
    """The protocol ``name`` on ``benchmark``; ``radius_override_m`` (``eval.success_radius_m``)
    replaces its radius when set (sweeps over the radius)."""
    check_protocol(name)
    bench = "ovon" if str(benchmark).startswith("ovon") else str(benchmark)
    if name == "paper":
        base = Protocol("paper", bench, 1.0, False)
    else:
        base = _OFFICIAL.get(bench, Protocol("official", bench, 0.25, True))
    if radius_override_m is None:
        return base
    return Protocol(base.name, base.benchmark, float(radius_override_m), base.requires_stop, base.max_steps)


def run_protocol(config: Any) -> Protocol:
    """The protocol a run is scored under (its headline numbers)."""
    e = config.eval
    return protocol_for(str(e.protocol), str(e.benchmark), e.success_radius_m)


def scored_protocols(config: Any) -> list[Protocol]:
    """Every protocol one trajectory of this run can be scored under: the run's own first, then each
    other protocol whose step budget is the same (GOAT: both; OVON: only its own). The radius
    override applies to the run's protocol only."""
    own = run_protocol(config)
    agent_steps = int(config.agent.max_steps)
    out = [own]
    for name in PROTOCOLS:
        if name == own.name:
            continue
        other = protocol_for(name, str(config.eval.benchmark))
        if other.step_budget(agent_steps) == own.step_budget(agent_steps):
            out.append(other)
    return out
