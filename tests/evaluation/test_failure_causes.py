"""Failure causes: one per failed subtask, by the documented order, from the environment's evidence."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest
from evalfakes import FakeEnv, StandInAgent, goat_episode

from metanav.agent.base import AgentReport, MapSnapshot
from metanav.config import load_config
from metanav.evaluation.run.runner import run_episode
from metanav.evaluation.scoring.failure_causes import (
    CAUSES,
    FailureEvidence,
    diagnose,
    markdown_table,
    semantic_id,
    tally,
)
from metanav.types import CameraIntrinsics, GoalInstance, GoalType, MapObject, Observation, Pose, Subtask

SOFA, ARMCHAIR = 5, 7


def _view() -> Observation:
    """40×40 view from (0, 1.5, 0) looking along +z (OpenCV axes), 2 m away: the left half is sofa 5,
    the right half armchair 7 — so the sofa's points lie at x < 0, the armchair's at x > 0, z = 2."""
    semantic = np.full((40, 40), SOFA, dtype=np.int32)
    semantic[:, 20:] = ARMCHAIR
    pose = np.eye(4)
    pose[:3, 3] = [0.0, 1.5, 0.0]
    return Observation(
        rgb=np.zeros((40, 40, 3), np.uint8), depth=np.full((40, 40), 2.0, np.float32),
        intrinsics=CameraIntrinsics.from_hfov(40, 40, 90.0), camera_pose=pose,
        agent_pose=Pose.from_yaw([0.0, 0.0, 0.0], 0.0), semantic=semantic,
    )


def _sofa_subtask() -> Subtask:
    goal = GoalInstance(object_id="sofa_5", category="sofa", position=np.array([-1.0, 0.4, 2.0]),
                        view_points=[np.array([-1.0, 0.0, 1.0])])
    return Subtask(goal_type=GoalType.OBJECT, category="sofa", goals=[goal])


def _evidence(**kw) -> FailureEvidence:
    plan = np.ones((40, 40), dtype=bool)  # 4 m × 4 m floor from (-2, 0)
    return FailureEvidence({SOFA: "sofa", ARMCHAIR: "armchair"}, 20, 0.0, kw.get("floor_plan", (plan, (-2.0, 0.0), 0.1)))


def _obj(object_id: int, category: str, x: float, z: float) -> MapObject:
    return MapObject(object_id, category, 0.9, np.array([x, 0.4, z]), np.array([x - 0.4, 0.0, z - 0.3]),
                     np.array([x + 0.4, 0.8, z + 0.3]))


def _snapshot(objects: list[MapObject], explored_rows: int = 10) -> MapSnapshot:
    occ = np.full((40, 40), -1, dtype=np.int8)
    occ[:explored_rows] = 0  # rows = z: the first metre explored → 25 % of the floor
    return MapSnapshot(frontiers=[], objects=objects, occupancy=occ, origin_xz=(-2.0, 0.0), resolution_m=0.1)


@dataclass
class _Agent:
    """The two things the evidence reads from an agent: its decisions and its map."""

    objects: list[MapObject]
    decisions: list[dict] = field(default_factory=list)

    def report(self) -> AgentReport:
        return AgentReport(decisions=list(self.decisions))

    def snapshot(self) -> MapSnapshot:
        return _snapshot(self.objects)


def _cause(evidence: FailureEvidence, snapshot: MapSnapshot, stopped: bool = False) -> tuple[str | None, dict]:
    return diagnose(evidence, _sofa_subtask(), success=False, stopped=stopped, shortest_path_m=3.0,
                    revisit_rate=0.25, snapshot=snapshot)


def test_semantic_ids_come_from_the_object_id() -> None:
    assert semantic_id("refrigerator_281") == 281 and semantic_id("coffee_table_12") == 12
    assert semantic_id("o1x") is None
    evidence = _evidence()
    assert evidence.goal_id(GoalInstance("sofa_5", "sofa", np.zeros(3), [])) == SOFA
    # an id whose semantic category disagrees names another object: never "seen"
    assert evidence.goal_id(GoalInstance("sofa_7", "sofa", np.zeros(3), [])) is None


def test_never_seen_splits_by_how_the_subtask_ended() -> None:
    evidence = _evidence()
    cause, detail = _cause(evidence, _snapshot([]))
    assert cause == "budget_spent_exploring"
    assert detail["seen"] is None  # no view carried a semantic channel
    assert detail["explored_share"] == pytest.approx(0.25) and detail["revisit_rate"] == 0.25
    assert _cause(evidence, _snapshot([]), stopped=True)[0] == "stopped_early"


def test_the_funnel_seen_mapped_recognised() -> None:
    evidence = _evidence()
    evidence.start_subtask()
    evidence.observe([_view()])
    cause, detail = _cause(evidence, _snapshot([]))
    assert cause == "seen_not_mapped" and detail["seen"] is True and detail["max_pixels"] == 800
    # an armchair mapped where the sofa stands is not the sofa
    assert _cause(evidence, _snapshot([_obj(1, "armchair", -1.0, 2.0)]))[0] == "seen_not_mapped"
    cause, detail = _cause(evidence, _snapshot([_obj(2, "sofa", -1.0, 2.0)]))
    assert cause == "mapped_not_recognised" and detail["map_id"] == 2
    # Phase 1 localized the sofa: recognised, not reached (the run still failed)
    agent = _Agent([_obj(2, "sofa", -1.0, 2.0)], [{"step": 3, "phase": "target", "winner": 2, "why": "found"}])
    evidence.after_act(agent)
    cause, detail = _cause(evidence, agent.snapshot())
    assert cause == "recognised_not_reached" and detail["target"]["goal_object_id"] == "sofa_5"
    assert detail["gave_up"] is False


def test_a_localized_distractor_is_named() -> None:
    evidence = _evidence()
    evidence.observe([_view()])
    agent = _Agent([_obj(4, "armchair", 1.0, 2.0), _obj(2, "sofa", -1.0, 2.0)],
                   [{"step": 1, "phase": "target", "winner": 4, "why": "looks like it"}])
    evidence.after_act(agent)
    cause, detail = _cause(evidence, agent.snapshot(), stopped=True)
    assert cause == "wrong_instance"
    (wrong,) = detail["distractors"]
    assert wrong["map_id"] == 4 and wrong["instance"] == {"id": ARMCHAIR, "category": "armchair"}
    assert wrong["distance_to_goal_m"] == pytest.approx(2.0, abs=0.2)
    assert detail["stopped_at_distractor"] is True
    # once the goal itself is localized too, the failure is the approach's
    agent.decisions.append({"step": 5, "phase": "target", "winner": 2, "why": "the sofa"})
    evidence.after_act(agent)
    assert _cause(evidence, agent.snapshot())[0] == "recognised_not_reached"


def test_success_and_questions_get_no_cause() -> None:
    evidence = _evidence()
    assert diagnose(evidence, _sofa_subtask(), success=True, stopped=True, shortest_path_m=1.0, revisit_rate=0.0) == (None, {})
    assert diagnose(evidence, _sofa_subtask(), success=None, stopped=True, shortest_path_m=None, revisit_rate=0.0) == (None, {})


class _WalledOffEnv(FakeEnv):
    """The fake room, except that no path leads to points with x > 9 (a goal behind a locked door)."""

    def geodesic_distance(self, start, goals) -> float:
        reachable = [g for g in goals if float(np.asarray(g)[0]) <= 9.0]
        return super().geodesic_distance(start, reachable) if reachable else float("inf")


def test_unreachable_goals_are_not_blamed_on_the_agent() -> None:
    config = load_config("fast", "metanav", ["agent.max_steps=6"])
    episode = goat_episode(0, [(3.0, 3.0), (9.5, 5.0), (5.0, 5.0)])
    episode.subtasks[0].goals[0].view_points = []  # bad input: a goal without view points
    records = run_episode(_WalledOffEnv(), StandInAgent(give_up_after=1), episode, config)
    assert [r.success for r in records] == [False, False, False]
    assert [r.failure_cause for r in records] == ["unreachable_goal", "unreachable_goal", "stopped_early"]
    assert "view point" in records[0].failure_detail["reason"]
    assert "reachable" in records[1].failure_detail["reason"]
    counts = tally(records)
    assert counts["failed_subtasks"] == 3 and sum(counts["overall"].values()) == 3
    assert list(counts["overall"]) == list(CAUSES)
    assert counts["overall"]["unreachable_goal"] == 2
    assert sum(sum(v.values()) for v in counts["per_goal_type"].values()) == 3
    table = markdown_table(counts)
    assert table[0].startswith("| cause | failed subtasks |") and len(table) == 2 + len(CAUSES) + 2
    assert table[2].startswith("| unreachable goal | 2 |")
