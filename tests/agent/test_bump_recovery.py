"""Remembered bumps can wall the agent in; the explorer forgets them before it gives up
(agent/motion.py, agent/exploration.py: the "clear costmap" recovery)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from metanav.agent.cycles import PlanningCycles
from metanav.agent.exploration import FrontierExplorer
from metanav.agent.motion import MotionMonitor
from metanav.agent.subtask import StepState, SubtaskLog
from metanav.config import load_config
from metanav.mapping.navmap import NavigableMap
from metanav.reflection.memory import EpisodicMemory
from metanav.reflection.reflector import Reflector
from metanav.types import Action, ActionKind, GoalType, Instruction

RES = 0.1
SIZE = 60  # a 6 m x 6 m room, all explored, walls at the border


def room() -> NavigableMap:
    explored = np.ones((SIZE, SIZE), dtype=bool)
    obstacle = np.zeros((SIZE, SIZE), dtype=bool)
    obstacle[[0, -1], :] = True
    obstacle[:, [0, -1]] = True
    return NavigableMap(explored, obstacle, (0.0, 0.0), RES, 0.0, 0.18)


def explorer(forget) -> tuple[FrontierExplorer, list[str]]:
    config = load_config("fast")
    log = SubtaskLog(lambda: 0)
    stops: list[str] = []

    def finish(now: StepState, why: str) -> Action:
        stops.append(why)
        return Action.stop(why)

    memory = EpisodicMemory(5)
    ex = FrontierExplorer(config, SimpleNamespace(), SimpleNamespace(navmap=room()), memory,
                          Reflector(SimpleNamespace(), config.reflection), PlanningCycles(memory, True, log), log, finish,
                          forget_obstacles=forget)
    return ex, stops


def state(t: int) -> StepState:
    return StepState(t=t, k=t, instruction=Instruction(GoalType.OBJECT, "sofa", category="sofa"),
                     position=np.array([3.0, 0.0, 3.0]), frontiers=[], objects=[], unknown_volume_m3=0.0,
                     views=[], goal_detections=[])


def steps_until_stop(ex: FrontierExplorer, stops: list[str], limit: int = 20) -> int:
    for t in range(1, limit + 1):
        action = ex._explore_without_frontiers(state(t))
        if action.kind == ActionKind.STOP:
            return t
    raise AssertionError(f"no stop within {limit} steps: {stops}")


def test_forget_bumps_empties_the_memory_and_counts() -> None:
    monitor = MotionMonitor(1.0)
    monitor.bumps = [np.array([1.0, 0.0, 1.0]), np.array([2.0, 0.0, 1.0])]
    assert monitor.forget_bumps() == 2
    assert monitor.bumps == [] and monitor.forget_bumps() == 0


def test_no_reachable_frontier_forgets_bumps_before_counting_toward_giving_up() -> None:
    patience = int(load_config("fast").agent.empty_frontier_patience)
    plain, plain_stops = explorer(None)
    without = steps_until_stop(plain, plain_stops)
    assert without == patience + 1 and plain_stops == ["nothing left to explore"]

    monitor = MotionMonitor(1.0)
    monitor.bumps = [np.array([3.3, 0.0, 3.0]), np.array([2.7, 0.0, 3.0])]  # a wall of guesses around the agent
    forgetting, stops = explorer(monitor.forget_bumps)
    first = forgetting._explore_without_frontiers(state(1))
    assert first.kind == ActionKind.MOVE and monitor.bumps == []  # forgotten, the agent keeps going
    assert any("forgot 2 remembered bumps" in f for f in forgetting._log.failures)
    assert steps_until_stop(forgetting, stops) == patience + 1  # then the usual patience, in full
