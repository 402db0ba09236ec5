"""A tiny world and a stand-in agent for testing the harness without the simulator or MetaNav.

The world is an open 10 m × 10 m room (no obstacles), so geodesic = Euclidean distance on the floor
and every metric can be computed by hand. The stand-in agent reads its target from the instruction
text ("goto X Z") and walks straight to it — optionally with a detour waypoint first, or giving up
early — so tests know exactly what SR, SPL and path lengths must come out.

Importable by module name (its folder is put on sys.path by the conftest files), so spawn workers
and Ray actors can unpickle these classes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from metanav.agent.base import AgentReport, MapSnapshot
from metanav.types import (
    Action,
    ActionKind,
    CameraIntrinsics,
    Episode,
    FrontierRegion,
    GoalInstance,
    GoalType,
    Instruction,
    MapObject,
    Observation,
    Pose,
    Reflection,
    StepResult,
    Subtask,
)

ROOM = 10.0
RES = 0.25


def goat_episode(index: int, goals_xz: list[tuple[float, float]], start_xz=(1.0, 1.0), types=None) -> Episode:
    types = types or [GoalType.OBJECT, GoalType.DESCRIPTION, GoalType.IMAGE]
    subtasks = []
    for k, (x, z) in enumerate(goals_xz):
        g = GoalInstance(object_id=f"o{k}", category=f"thing{k}", position=np.array([x, 0.5, z]),
                         view_points=[np.array([x, 0.0, z])])
        subtasks.append(Subtask(goal_type=types[k % len(types)], category=f"thing{k}", goals=[g],
                                description=f"goto {x} {z}"))
    return Episode(episode_id=str(index), scene_id="fake/room", benchmark="goat",
                   start=Pose.from_yaw([start_xz[0], 0.0, start_xz[1]], 0.0), subtasks=subtasks)


def eqa_episode(index: int, goal_xz: tuple[float, float], answer: str, reference_path: float | None) -> Episode:
    x, z = goal_xz
    g = GoalInstance(object_id="q", category="thing", position=np.array([x, 0.5, z]), view_points=[np.array([x, 0.0, z])])
    st = Subtask(goal_type=GoalType.QUESTION, category="thing", goals=[g], question=f"goto {x} {z}",
                 answer=answer, description=f"goto {x} {z}")
    return Episode(episode_id=f"q{index}", scene_id="fake/room", benchmark="eqa",
                   start=Pose.from_yaw([1.0, 0.0, 1.0], 0.0), subtasks=[st], reference_path_length=reference_path)


def make_goat_episodes(n: int) -> list[Episode]:
    rng = np.random.default_rng(7)
    eps = []
    for i in range(n):
        goals = [tuple(np.round(rng.uniform(1.0, 9.0, size=2), 2)) for _ in range(2)]
        eps.append(goat_episode(i, goals))
    return eps


class FakeEnv:
    """Open square room; observations are small images whose colours depend on the pose."""

    def __init__(self, max_step_m: float = 1.0) -> None:
        self.max_step_m = max_step_m
        self.episode: Episode | None = None
        self._pose = Pose.from_yaw([0.0, 0.0, 0.0], 0.0)
        self.intr = CameraIntrinsics.from_hfov(32, 32, 90.0)

    def load_episode(self, episode: Episode) -> None:
        self.episode = episode
        self._pose = Pose(episode.start.position.copy(), episode.start.rotation.copy())

    def instruction(self, i: int) -> Instruction:
        st = self.episode.subtasks[i]
        text = st.question or st.description or ""
        return Instruction(goal_type=st.goal_type, text=text, category=st.category, subtask_index=i,
                           episode_id=self.episode.episode_id)

    def observe(self, first: bool = False) -> list[Observation]:
        n = 3 if first else 1
        out = []
        x, _, z = self._pose.position
        for v in range(n):
            yy, xx = np.mgrid[0:32, 0:32]
            rgb = np.stack([(xx * 8 + x * 20) % 256, (yy * 8 + z * 20) % 256, np.full_like(xx, 40 * v)], -1).astype(np.uint8)
            T = np.eye(4)
            T[:3, 3] = self._pose.position + [0, 1.5, 0]
            out.append(Observation(rgb=rgb, depth=np.ones((32, 32), np.float32), intrinsics=self.intr,
                                   camera_pose=T, agent_pose=self._pose, view_index=v))
        return out

    def execute(self, action: Action) -> StepResult:
        target = np.asarray(action.target, dtype=np.float64).copy()
        target[1] = 0.0
        target[[0, 2]] = np.clip(target[[0, 2]], 0.0, ROOM)
        p = self._pose.position
        d = target - p
        dist = float(np.linalg.norm(d))
        step = min(dist, self.max_step_m)
        new = p + (d / dist * step if dist > 0 else 0.0)
        self._pose = Pose(new, self._pose.rotation)
        return StepResult(observations=[], pose=self._pose, distance_moved=step)

    @property
    def pose(self) -> Pose:
        return self._pose

    def geodesic_distance(self, start, goals) -> float:
        s = np.asarray(start, dtype=np.float64)[[0, 2]]
        return float(min(np.linalg.norm(np.asarray(g, dtype=np.float64)[[0, 2]] - s) for g in goals))

    def semantic_categories(self) -> dict[int, str]:
        return {}

    def floor_plan(self):
        n = int(ROOM / RES)
        plan = np.ones((n, n), dtype=bool)
        plan[:, 0] = plan[:, -1] = plan[0, :] = plan[-1, :] = False
        return plan, (0.0, 0.0), RES

    def close(self) -> None:
        pass


@dataclass
class StandInAgent:
    """Walks to the "goto X Z" point of the instruction; ``detour`` visits a waypoint first;
    ``give_up_after`` stops early (a failure); ``answer`` is what it answers to questions."""

    detour: tuple[float, float] | None = None
    give_up_after: int | None = None
    answer: str = "blue"
    sleep_s: float = 0.0
    corrupt_map: bool = False  # snapshot() gives an occupancy grid no drawer can read (strings)
    _target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    _report: AgentReport = field(default_factory=AgentReport)
    _visited: list = field(default_factory=list)
    _waypoints: list = field(default_factory=list)
    _steps: int = 0

    def reset(self, instruction: Instruction, new_episode: bool) -> None:
        words = instruction.text.split()
        x, z = float(words[1]), float(words[2])
        self._target = np.array([x, 0.0, z])
        self._waypoints = ([np.array([self.detour[0], 0.0, self.detour[1]])] if self.detour else []) + [self._target]
        self._report = AgentReport()
        self._steps = 0
        self._question = instruction.goal_type == GoalType.QUESTION
        if new_episode:
            self._visited = []

    def act(self, observations: list[Observation]) -> Action:
        if self.sleep_s:
            time.sleep(self.sleep_s)
        pos = observations[0].agent_pose.position
        self._visited.append(pos.copy())
        self._report.trajectory.append(pos.copy())
        self._steps += 1
        r = self._report
        for key, val in (("projection", 2.0), ("fusion", 10.0), ("scoring", 0.5)):
            r.latency_ms.setdefault(key, []).append(val + self._steps)
        if self._steps % 3 == 1:
            r.calls["navigation"] = r.calls.get("navigation", 0) + 1
            r.latency_ms.setdefault("vlm", []).append(100.0)
        if self._steps == 2:
            r.calls["reflection"] = r.calls.get("reflection", 0) + 1
            r.latency_ms.setdefault("reflection", []).append(200.0)
            r.reflections.append(Reflection(avoid=["the corner"], try_next=["frontier 1"], evidence="no gain",
                                            avoid_regions=[(float(pos[0]), float(pos[2]), 0.8)], try_frontier_ids=[1], step=self._steps))
            r.repaired_answers += 1
        if self.give_up_after is not None and self._steps > self.give_up_after:
            return Action.stop("giving up")
        while self._waypoints and np.linalg.norm((self._waypoints[0] - pos)[[0, 2]]) < 1e-6:
            self._waypoints.pop(0)
        if not self._waypoints:
            if self._question:
                self._report.answer = self.answer
                return Action(ActionKind.ANSWER, answer=self.answer)
            return Action.stop("reached")
        return Action.move(self._waypoints[0], rationale="toward target")

    def report(self) -> AgentReport:
        return self._report

    def snapshot(self) -> MapSnapshot:
        n = int(ROOM / RES)
        occ = np.full((n, n), -1, dtype=np.int8)
        for p in self._visited:
            c, r = int(p[0] / RES), int(p[2] / RES)
            occ[max(r - 6, 0): r + 6, max(c - 6, 0): c + 6] = 0
        occ[:, 0] = 1
        if self.corrupt_map:
            occ = np.array([["corrupt", "grid"]], dtype=object)
        f = FrontierRegion(region_id=1, centroid=np.array([5.0, 0.0, 5.0]), extent_min=np.array([4.5, 0.0, 4.5]),
                           extent_max=np.array([5.5, 0.0, 5.5]), num_voxels=10, approach_point=np.array([5.0, 0.0, 5.0]))
        o = MapObject(object_id=1, category="chair", confidence=0.9, centroid=np.array([2.0, 0.4, 7.0]),
                      bbox_min=np.array([1.8, 0.0, 6.8]), bbox_max=np.array([2.2, 0.8, 7.2]))
        return MapSnapshot(frontiers=[f], objects=[o], occupancy=occ, origin_xz=(0.0, 0.0), resolution_m=RES)


@dataclass
class FakeJudgeResult:
    score: int
    status: str = "parsed"
    latency_ms: float = 1.0


class FakeBackend:
    """Judges like OpenEQA with exact matching: 5 for the reference answer, 1 otherwise."""

    name = "fake"

    def judge(self, request) -> FakeJudgeResult:
        ok = (request.candidate_answer or "").strip().lower() == request.reference_answer.strip().lower()
        return FakeJudgeResult(5 if ok else 1)

    def close(self) -> None:
        pass


@dataclass
class FakeFactory:
    detour: tuple[float, float] | None = None
    give_up_after: int | None = None
    sleep_s: float = 0.0
    corrupt_map: bool = False

    def make_env(self, config):
        return FakeEnv(config.sensor.max_step_m)

    def make_backend(self, config):
        return FakeBackend()

    def make_agent(self, config, env, backend, seed):
        return StandInAgent(detour=self.detour, give_up_after=self.give_up_after, sleep_s=self.sleep_s,
                            corrupt_map=self.corrupt_map)
