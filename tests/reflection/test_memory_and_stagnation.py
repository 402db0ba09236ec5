"""The episodic buffer summarizes at K and clears; stagnation fires exactly per Eq. 5."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import pytest

from metanav.reflection.memory import EpisodicMemory
from metanav.reflection.stagnation import StagnationDetector
from metanav.types import EpisodicEntry


def _entry(step: int) -> EpisodicEntry:
    return EpisodicEntry(step=step, position=np.array([step, 0.0, 0.0]), action=f"go f{step}", rationale="r")


class _ConcatSummarizer:
    """A real summarizer of the simplest kind: appends the steps it compressed."""

    def __init__(self) -> None:
        self.calls: list[list[int]] = []

    def __call__(self, previous: str, entries: Sequence[EpisodicEntry]) -> str:
        steps = [e.step for e in entries]
        self.calls.append(steps)
        return (previous + " | " if previous else "") + "steps " + ",".join(map(str, steps))


def test_buffer_summarizes_at_k_and_clears() -> None:
    summarizer = _ConcatSummarizer()
    memory = EpisodicMemory(3, summarizer)
    assert memory.add(_entry(0)) is False and memory.add(_entry(1)) is False
    assert [e.step for e in memory.entries] == [0, 1]
    assert memory.add(_entry(2)) is True
    assert memory.entries == [] and memory.long_term == "steps 0,1,2"
    for s in (3, 4):
        memory.add(_entry(s))
    assert summarizer.calls == [[0, 1, 2]]
    memory.add(_entry(5))
    assert summarizer.calls == [[0, 1, 2], [3, 4, 5]]
    assert memory.long_term == "steps 0,1,2 | steps 3,4,5" and memory.num_summaries == 2


def test_without_summarizer_the_buffer_slides() -> None:
    memory = EpisodicMemory(3, None)
    for s in range(7):
        assert memory.add(_entry(s)) is False
    assert [e.step for e in memory.entries] == [4, 5, 6]
    assert memory.long_term == "" and memory.num_summaries == 0


def test_footprints_and_clear() -> None:
    memory = EpisodicMemory(5, _ConcatSummarizer())
    memory.add_footprint(np.array([1.0, 0.0, 2.0]), 0)
    memory.add_footprint(np.array([1.5, 0.0, 2.0]), 1)
    np.testing.assert_allclose(memory.visited, [[1, 0, 2], [1.5, 0, 2]])
    np.testing.assert_array_equal(memory.visit_steps, [0, 1])
    memory.add(_entry(0))
    memory.clear()
    assert memory.visited.shape == (0, 3) and memory.entries == [] and memory.long_term == ""


def test_memory_rejects_bad_input() -> None:
    with pytest.raises(ValueError):
        EpisodicMemory(0)
    memory = EpisodicMemory(2)
    with pytest.raises(TypeError):
        memory.add("not an entry")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        memory.add_footprint(np.array([np.nan, 0.0, 0.0]), 0)
    bad = EpisodicMemory(1, lambda prev, entries: 42)  # type: ignore[arg-type,return-value]
    with pytest.raises(TypeError, match="str"):
        bad.add(_entry(0))


def _run(detector: StagnationDetector, volumes: list[float]) -> list[int]:
    return [t for t, v in enumerate(volumes) if detector.update(v, t)]


def test_fires_after_n_consecutive_low_gain_steps() -> None:
    # gains: t1 = 5 (good), t2..t4 = 0.1 (low) → fires at t4 (3 consecutive), ε = 0.5
    d = StagnationDetector(epsilon_gain=0.5, n_stag=3, t_cool=5)
    assert _run(d, [100, 95, 94.9, 94.8, 94.7]) == [4]


def test_a_good_step_restarts_the_count() -> None:
    d = StagnationDetector(epsilon_gain=0.5, n_stag=3, t_cool=0)
    # gains: 0.1, 0.1, 2.0 (good), 0.1, 0.1, 0.1 → fires only at t6
    assert _run(d, [50, 49.9, 49.8, 47.8, 47.7, 47.6, 47.5]) == [6]


def test_gain_equal_to_epsilon_is_not_low() -> None:
    d = StagnationDetector(epsilon_gain=0.5, n_stag=2, t_cool=0)
    assert _run(d, [10.0, 9.5, 9.0, 8.5]) == []  # g = 0.5 each: not < ε


def test_cooldown_is_respected() -> None:
    d = StagnationDetector(epsilon_gain=0.5, n_stag=2, t_cool=4)
    flat = [10.0] * 12  # every gain is 0 from t1 on
    fired = _run(d, flat)
    assert fired == [2, 6, 10]  # first after N_stag = 2 low steps, then every T_cool = 4 steps
    assert all(b - a >= 4 for a, b in itertools.pairwise(fired))


def test_negative_gain_counts_as_low() -> None:
    # the unknown volume can grow (the map region is extended): that is no progress either
    d = StagnationDetector(epsilon_gain=0.5, n_stag=2, t_cool=0)
    assert _run(d, [10.0, 12.0, 13.0]) == [2]


def test_detector_rejects_bad_input() -> None:
    with pytest.raises(ValueError):
        StagnationDetector(0.5, 0, 1)
    with pytest.raises(ValueError):
        StagnationDetector(0.5, 1, -1)
    with pytest.raises(ValueError):
        StagnationDetector(0.5, 1, 1).update(float("nan"), 0)


def test_reflection_request_without_episodic_memory_has_no_history() -> None:
    from metanav.reflection.config import ReflectionConfig
    from metanav.reflection.reflector import Reflector
    from metanav.types import GoalType, Instruction

    memory = EpisodicMemory(5, None)
    for s in range(3):
        memory.add(_entry(s))
        memory.add_footprint(np.array([s, 0.0, 0.0]), s)
    instruction = Instruction(GoalType.OBJECT, "Find the bed.", category="bed")
    args = (instruction, memory, _entry(3), [], np.zeros(3), [0.1, 0.0], [], 4)
    full = Reflector(None, ReflectionConfig()).build_request(*args)  # type: ignore[arg-type]
    bare = Reflector(None, ReflectionConfig(episodic_memory=False)).build_request(*args)  # type: ignore[arg-type]
    assert [e.step for e in full.short_term] == [0, 1, 2, 3] and len(full.visited) == 3
    assert bare.short_term == [] and bare.long_term_summary == "" and bare.visited == []
    assert bare.recent_gains == [0.1, 0.0]
