"""D3 offline: "w/o long-term summary" and "w/o episodic memory" are different mechanisms, not copies.

The same history of planning cycles goes through each variant's real episodic memory (the agent's
own PlanningCycles, EpisodicMemory and the offline summarizer): a frontier reached without gain is
remembered for the whole episode by the full agent (S_lt keeps it after it leaves the K-window),
only while it is in the K-window without summaries, and never without episodic memory — and the
offline scorer and reflection read exactly that.
"""

from __future__ import annotations

import numpy as np
import pytest

from metanav.agent import build_agent
from metanav.agent.subtask import StepState
from metanav.config import load_config
from metanav.reasoning.base import SummaryRequest
from metanav.reasoning.rules import buffer_dead_ends, rule_summary, summary_dead_ends
from metanav.types import EpisodicEntry, FrontierRegion, GoalType, Instruction

DEAD_END = (4.0, 1.0)  # frontier 3's target: reached, nothing new behind it


class _NoPerception:
    def detect(self, observation):  # never called: the test drives the memory, not the views
        raise AssertionError("no views in this test")


def _agent(variant: str):
    config = load_config("fast", variant, ["reflection.buffer_size=2"])
    from metanav.reasoning import build_backend

    agent = build_agent(config, _NoPerception(), build_backend(config.reasoning))
    agent.reset(Instruction(GoalType.OBJECT, "Find the bed.", category="bed", episode_id="m"), new_episode=True)
    return agent


def _cycles(agent, count: int) -> None:
    """Cycle 0 walks to frontier 3 at DEAD_END and uncovers nothing; later cycles explore elsewhere."""
    volume = 100.0
    agent.cycles.open(0, np.zeros(3), f"go to frontier 3 at ({DEAD_END[0]:.1f}, {DEAD_END[1]:.1f})", "x", 3, volume)
    volume -= 0.05
    for i in range(1, count):
        start = np.array([DEAD_END[0], 0.0, DEAD_END[1]]) if i == 1 else np.array([-2.0 * i, 0.0, 3.0])
        agent.cycles.open(i, start, f"go to frontier {10 + i} at ({-2.0 * (i + 1):.1f}, 3.0)", "x", 10 + i, volume)
        volume -= 3.0  # these cycles uncover plenty
    agent.cycles.close(volume)


def _frontier(fid: int, x: float, z: float) -> FrontierRegion:
    c = np.array([x, 0.0, z])
    return FrontierRegion(fid, c, c - 0.5, c + 0.5, 40, c.copy())


def _score_of_dead_end(agent) -> tuple[float, str]:
    frontiers = [_frontier(3, *DEAD_END), _frontier(9, -3.0, 5.0)]
    now = StepState(t=10, k=10, instruction=agent._instruction, position=np.zeros(3), frontiers=frontiers, objects=[],
                    unknown_volume_m3=0.0, views=[], goal_detections=[])
    request = agent.explorer.scoring_request(now, frontiers)
    scores, reasons = agent.backend.frontier_scores(request)
    return scores[3], reasons[3]


@pytest.mark.parametrize("cycles", [2, 6])
def test_the_three_memories_remember_a_dead_end_differently(cycles: int) -> None:
    full, no_summary, no_memory = _agent("metanav"), _agent("no-summary"), _agent("no-episodic-memory")
    for agent in (full, no_summary, no_memory):
        _cycles(agent, cycles)
    s_full, why_full = _score_of_dead_end(full)
    s_window, why_window = _score_of_dead_end(no_summary)
    s_none, why_none = _score_of_dead_end(no_memory)
    assert "tried without gain" in why_full and "tried without gain" not in why_none
    assert s_full < s_none
    if cycles == 2:  # still in the K-window: without summaries the buffer remembers it too
        assert "tried without gain" in why_window and s_window == pytest.approx(s_full)
    else:  # K = 2 cycles later it slid out of the window; only S_lt still holds it
        assert full.memory.num_summaries >= 2 and "tried without gain" in full.memory.long_term
        assert "tried without gain" not in why_window and s_window == pytest.approx(s_none)
    # the reflection reads the same memory (no B_st / S_lt at all without episodic memory)
    reflections = {}
    for name, agent in (("full", full), ("none", no_memory)):
        request = agent.reflection.reflector.build_request(
            agent._instruction, agent.memory, agent.cycles.open_entry, [_frontier(9, -3.0, 5.0)], np.zeros(3),
            [0.0, 0.0, 0.0], [], 10)
        reflections[name] = agent.backend.reflect(request).reflection
    assert any(abs(x - DEAD_END[0]) < 0.2 and abs(z - DEAD_END[1]) < 0.2 for x, z, _ in reflections["full"].avoid_regions)
    assert not reflections["none"].avoid_regions


def test_dead_ends_survive_every_compression_of_the_summary() -> None:
    entries = [
        EpisodicEntry(0, np.zeros(3), "go to frontier 3 at (4.0, 1.0)", "x", 3, 0.05),
        EpisodicEntry(2, np.array([4.1, 0.0, 1.2]), "go to frontier 4 at (8.0, 1.0)", "x", 4, 2.0),
    ]
    assert buffer_dead_ends(entries) == [(4.0, 1.0)]  # reached (the next cycle began there), no gain
    chosen_twice = [EpisodicEntry(i, np.array([0.0, 0.0, -i]), "go to frontier 5 at (9.0, 9.0)", "x", 5, 0.1)
                    for i in range(2)]
    assert buffer_dead_ends(chosen_twice) == [(9.0, 9.0)]
    assert buffer_dead_ends([entries[1], entries[1]]) == []  # chosen twice but it paid off
    text = rule_summary(SummaryRequest(Instruction(GoalType.OBJECT, "Find the bed.", category="bed"), "", entries))
    for k in range(20):  # many more segments than the summary keeps lines
        later = [EpisodicEntry(10 + k, np.array([float(k), 0.0, 5.0]), f"go to frontier {20 + k} at ({k}.0, 6.0)",
                               "x", 20 + k, 3.0)]
        text = rule_summary(SummaryRequest(Instruction(GoalType.OBJECT, "Find the bed.", category="bed"), text, later))
    assert text.startswith("Earlier:") and (4.0, 1.0) in summary_dead_ends(text)
