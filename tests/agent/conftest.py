"""Crafted houses for the agent's scenario tests, built from the simulator's public pieces.

The embedded generator draws houses from a seed; the scenarios here need a *specific* layout (a dead
end behind a doorway too narrow to pass, a target behind a wall ...). So a test describes rooms,
doors and objects, and :func:`crafted_world` builds the same ``World`` (mesh, renderer, navigable
map) the generator's houses get. :func:`crafted_env` returns the real ``EmbeddedEnv`` over it.
Only the tests use the simulator; the agent still sees observations only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from metanav.config import load_config
from metanav.sim.config import SimConfig
from metanav.sim.goals import view_points
from metanav.sim.house import Box, Door, House, ObjectInstance, Room
from metanav.sim.meshes import build_scene_mesh
from metanav.sim.navigation import NavMap
from metanav.sim.render import Renderer
from metanav.sim.vocabulary import load_vocabulary
from metanav.sim.world import World
from metanav.types import Episode, GoalInstance, GoalType, Pose, Subtask

SCENE_ID = "embedded/seed-00000"  # the crafted world stands in for house 0


@dataclass
class Item:
    """An object to place: category, footprint centre (x, z), yaw, colour; size from the vocabulary."""

    category: str
    x: float
    z: float
    yaw: float = 0.0
    color: str = "brown"
    material: str = "wood"
    room: int = 0
    base_y: float = 0.0


def _walls(rooms: Sequence[Room], doors: Sequence[Door], thickness: float, height: float) -> list[Box]:
    """Every room edge becomes a wall box with the door openings on that line cut out."""
    boxes: list[Box] = []
    t = thickness
    for r in rooms:
        edges = [("h", r.z0, r.x0, r.x1), ("h", r.z1, r.x0, r.x1), ("v", r.x0, r.z0, r.z1), ("v", r.x1, r.z0, r.z1)]
        for orient, c, a0, a1 in edges:
            pieces = [[a0 - t / 2, a1 + t / 2]]
            for d in doors:
                if d.orient != orient or abs(d.coord - c) > 1e-6:
                    continue
                lo, hi = d.center - d.width / 2, d.center + d.width / 2
                nxt = []
                for s, e in pieces:
                    if hi <= s or lo >= e:
                        nxt.append([s, e])
                        continue
                    nxt += [[s, lo], [hi, e]]
                pieces = nxt
            for s, e in pieces:
                if e - s <= 1e-6:
                    continue
                if orient == "h":
                    boxes.append(Box(np.array([s, 0.0, c - t / 2]), np.array([e, height, c + t / 2])))
                else:
                    boxes.append(Box(np.array([c - t / 2, 0.0, s]), np.array([c + t / 2, height, e])))
    return boxes


def crafted_world(
    rooms: Sequence[tuple[str, float, float, float, float]],
    doors: Sequence[tuple[str, float, float, float]],
    items: Sequence[Item],
    agent_radius_m: float = 0.18,
    agent_height_m: float = 1.5,
) -> World:
    """``rooms``: (room type, x0, z0, x1, z1); ``doors``: (orient "h"/"v", coord, centre, width)."""
    cfg = SimConfig()
    vocab = load_vocabulary()
    room_objs = [Room(i, f"{kind} {i}", kind, x0, z0, x1, z1, is_corridor=(kind == "hallway"))
                 for i, (kind, x0, z0, x1, z1) in enumerate(rooms)]
    door_objs = [Door(i, o, c, m, w, (0, 0), narrow=w < 0.7) for i, (o, c, m, w) in enumerate(doors)]
    walls = _walls(room_objs, door_objs, cfg.wall_thickness_m, cfg.wall_height_m)
    objects = []
    for n, it in enumerate(items, start=1):
        spec = vocab.category(it.category)
        objects.append(ObjectInstance(
            instance_id=n, object_id=f"{it.category.replace(' ', '_')}_{n}", category=it.category, room_id=it.room,
            center_xz=np.array([it.x, it.z]), base_y=it.base_y, yaw=it.yaw, dims=np.array(spec.size, dtype=np.float64),
            color=it.color, material=it.material, size_label="medium", placement=spec.placement,
        ))
    house = House(0, cfg, room_objs, door_objs, walls, objects, vocab)
    mesh = build_scene_mesh(house)
    return World(house, mesh, Renderer(house, mesh), NavMap(house, agent_radius_m, agent_height_m, mesh=mesh))


def goal_episode(world: World, start_xz: tuple[float, float], start_yaw: float, categories: Sequence[str],
                 episode_id: str = "crafted-0", reachable: bool = True) -> Episode:
    """A GOAT-style episode with one object subtask per category (every instance accepted).

    ``reachable=False`` allows goals without navigable view points (a sealed-off target)."""
    subtasks = []
    for cat in categories:
        goals = []
        for obj in world.house.objects_of(cat):
            vps = view_points(world, obj, 1.0, 0.25, 1.5, 12)
            goals.append(GoalInstance(obj.object_id, cat, obj.position, [v.position for v in vps]))
        if not goals or (reachable and not any(g.view_points for g in goals)):
            raise ValueError(f"crafted house has no visible {cat!r} to make a goal of")
        subtasks.append(Subtask(GoalType.OBJECT, cat, goals))
    start = Pose.from_yaw(np.array([start_xz[0], 0.0, start_xz[1]]), start_yaw)
    return Episode(episode_id, SCENE_ID, "goat", start, subtasks)


def small_config(agent: str, *overrides: str) -> Any:
    """Small, fast settings: 96 px views, the agent variant, extra overrides."""
    return load_config("fast", agent, ["sensor.width=96", "sensor.height=96", *overrides])


@pytest.fixture
def crafted_env(monkeypatch: pytest.MonkeyPatch):
    """Factory: ``crafted_env(world, config)`` → the real EmbeddedEnv, serving the crafted world."""
    from metanav.envs import embedded

    def make(world: World, config: Any) -> Any:
        monkeypatch.setattr(embedded, "world_for_config", lambda seed, cfg: world)
        return embedded.EmbeddedEnv(config)

    return make


@pytest.fixture(scope="session")
def offline_backend_factory():
    """A new offline reasoning backend per call (the embedding model itself is shared by the process)."""
    from metanav.reasoning import build_backend

    def make(config: Any) -> Any:
        return build_backend(config.reasoning)

    return make


@pytest.fixture(scope="session")
def crafted():
    """The builders above, for test modules (``--import-mode=importlib`` cannot import conftest)."""
    from types import SimpleNamespace

    return SimpleNamespace(Item=Item, world=crafted_world, episode=goal_episode, config=small_config)
