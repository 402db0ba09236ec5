"""Fixtures of the simulator tests: small houses and small images keep the whole area under ~1 min."""

from __future__ import annotations

import pytest

from metanav.config import MetaNavConfig, load_config
from metanav.sim.world import World, world_for_config

SMALL = [
    "sim.min_rooms=4",
    "sim.max_rooms=6",
    "sim.episodes_per_house=3",
    "sim.image_goal_size=64",
    "sim.goat_min_subtasks=5",
    "sim.goat_max_subtasks=6",
    "sensor.width=96",
    "sensor.height=96",
]


@pytest.fixture(scope="session")
def small_config() -> MetaNavConfig:
    return load_config("fast", overrides=SMALL)


@pytest.fixture(scope="session")
def small_world(small_config: MetaNavConfig) -> World:
    return world_for_config(3, small_config)
