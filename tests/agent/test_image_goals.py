"""Image goals: the agent reads the goal picture with its perception and names the centred object first."""

from __future__ import annotations

import numpy as np

from metanav.agent.metanav import _image_goal_rank
from metanav.config import load_config
from metanav.envs.embedded import EmbeddedEnv
from metanav.perception import build_perception
from metanav.sim.episodes import make_episodes
from metanav.types import CameraIntrinsics, Detection, GoalType, Observation, Pose


def test_centred_small_object_beats_large_object_at_the_edge() -> None:
    big_edge = np.zeros((100, 100), bool)
    big_edge[:, :40] = True
    small_centre = np.zeros((100, 100), bool)
    small_centre[45:55, 45:55] = True
    ranked = sorted(
        [Detection("sofa", 0.9, big_edge), Detection("cup", 0.9, small_centre)],
        key=lambda d: _image_goal_rank(d, 100, 100),
    )
    assert [d.category for d in ranked] == ["cup", "sofa"]
    assert _image_goal_rank(Detection("none", 0.9, np.zeros((100, 100), bool)), 100, 100) == float("inf")


def test_embedded_image_goals_name_their_category_first() -> None:
    config = load_config("fast")
    env = EmbeddedEnv(config)
    hits, total = 0, 0
    for episode in make_episodes("goat", 2, 7, config):
        env.load_episode(episode)
        perception = build_perception(config.perception, env.semantic_categories())
        for index, subtask in enumerate(episode.subtasks):
            if subtask.goal_type != GoalType.IMAGE:
                continue
            instruction = env.instruction(index)
            assert instruction.image is not None and instruction.image_semantic is not None
            h, w = instruction.image.shape[:2]
            view = Observation(
                instruction.image, np.zeros((h, w), np.float32), CameraIntrinsics.from_hfov(w, h, 90.0),
                np.eye(4), Pose.from_yaw([0, 0, 0], 0.0), semantic=instruction.image_semantic,
            )
            detections = perception.detect(view)
            ranked = sorted(detections, key=lambda d: _image_goal_rank(d, w, h))
            total += 1
            hits += bool(ranked) and ranked[0].category == subtask.category
    env.close()
    assert total >= 3
    assert hits >= total - 1, f"goal category ranked first for only {hits} of {total} image goals"
