"""Whole-view matching of a goal picture: each place's view once per goal, not every step's."""

from __future__ import annotations

import numpy as np
import pytest

from metanav.agent.image_goal import GoalPictureRecognition
from metanav.geometry import camera_to_world, quat_from_yaw
from metanav.perception.config import PerceptionConfig
from metanav.types import CameraIntrinsics, GoalType, Instruction, Observation, Pose


def _view(x: float, yaw: float) -> Observation:
    k = CameraIntrinsics.from_hfov(160, 120, 90.0)
    rgb = np.kron(np.random.default_rng(0).integers(0, 255, (15, 20, 3)), np.ones((8, 8, 1))).astype(np.uint8)
    pose = camera_to_world(np.array([x, 0.0, 0.0]), quat_from_yaw(yaw), 1.5, 0.0)
    return Observation(rgb=rgb, depth=np.full((120, 160), 2.0, np.float32), intrinsics=k, camera_pose=pose,
                       agent_pose=Pose.from_yaw(np.array([x, 0.0, 0.0]), yaw))


def _image_goal(seed: int) -> Instruction:
    picture = np.random.default_rng(seed).integers(0, 255, (96, 128, 3)).astype(np.uint8)
    return Instruction(GoalType.IMAGE, "Find the object shown in the image.", image=picture)


def _frames_matched(recognition: GoalPictureRecognition, steps: list[list[Observation]]) -> list[int]:
    counts: list[int] = []
    matcher = recognition.matcher
    assert matcher is not None
    update = matcher.update

    def counting(objects, frames=()):
        counts.append(len(frames))
        return update(objects, frames)

    matcher.update = counting  # type: ignore[method-assign]
    for frames in steps:
        recognition.update([], frames)
    return counts


@pytest.mark.parametrize("new_views_only", [True, False])
def test_a_repeated_view_is_matched_once_per_goal(new_views_only: bool) -> None:
    recognition = GoalPictureRecognition(PerceptionConfig(image_goal_new_views_only=new_views_only), 90.0)
    recognition.start(_image_goal(1), [])
    here = [_view(0.0, 0.0), _view(0.0, 1.2)]
    counts = _frames_matched(recognition, [here, here, [_view(0.1, 0.1)], [_view(2.0, 0.0)]])
    assert counts == ([2, 0, 0, 1] if new_views_only else [2, 2, 1, 1])
    recognition.start(_image_goal(2), [])  # a new goal picture: the same places are worth matching again
    assert _frames_matched(recognition, [here]) == [2]
