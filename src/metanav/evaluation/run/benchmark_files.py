"""Reading real benchmark files: every episode of the GOAT-Bench, HM3D-OVON or A-EQA files at a path.

A module of its own because two run modules read the files: the harness takes a run's episodes from
them (:func:`metanav.evaluation.run.harness.load_episodes`) and the benchmark vocabulary takes every
category they name (:mod:`metanav.evaluation.run.vocabulary`). The harness imports the vocabulary, so
the loader cannot live in the harness without the two importing each other.
"""

from __future__ import annotations

from metanav.config import ConfigError
from metanav.types import Episode


def load_benchmark_files(benchmark: str, data: str) -> list[Episode]:
    """Every episode of the real benchmark files at ``data`` (all their scenes)."""
    if benchmark == "goat":
        from metanav.benchmarks.goat import load_goat

        episodes = load_goat(data)
    elif benchmark == "ovon":
        from metanav.benchmarks.ovon import load_ovon

        episodes = load_ovon(data)
    else:
        from metanav.benchmarks.aeqa import load_aeqa

        episodes = load_aeqa(data)
    if not episodes:
        raise ConfigError(f"no {benchmark} episodes found in {data}")
    return list(episodes)
