"""Reading an image goal: what the agent's perception sees in the goal picture (GOAT image tasks).

GOAT-Bench hands the agent the RGB picture and its camera only — no category, no instance ids — so
the agent runs its own detector on it, like on any view, and ranks the detections by how likely each
is the goal object. The ranked categories go to the backend as text context (``goal_detections``).
"""

from __future__ import annotations

import numpy as np

from metanav.types import CameraIntrinsics, Detection, GoalType, Instruction, MapObject, Observation, Pose


def image_goal_categories(instruction: Instruction, perception: object, default_hfov_deg: float,
                          failures: list[str]) -> list[str]:
    """The categories perception sees in the goal picture, most likely goal first ([] for other goals).

    Problems (a malformed picture, a detector that cannot read it) are appended to ``failures`` and
    leave the list empty: the agent then scores without it.
    """
    if instruction.goal_type != GoalType.IMAGE or instruction.image is None:
        return []
    image = np.asarray(instruction.image)
    if image.ndim != 3 or image.shape[2] != 3:
        failures.append(f"image goal has shape {image.shape}, expected (H, W, 3): no detections")
        return []
    h, w = image.shape[:2]
    intrinsics = instruction.image_intrinsics
    if intrinsics is None or (intrinsics.width, intrinsics.height) != (w, h):
        intrinsics = CameraIntrinsics.from_hfov(w, h, float(default_hfov_deg))
    # the goal picture is pixels only (GOAT-Bench): no semantic channel, so ground-truth
    # perception cannot read it; an RGB detector can
    obs = Observation(
        rgb=image.astype(np.uint8, copy=False),
        depth=np.zeros((h, w), dtype=np.float32),
        intrinsics=intrinsics,
        camera_pose=np.eye(4),
        agent_pose=Pose.from_yaw(np.zeros(3), 0.0),
    )
    try:
        detections = perception.detect(obs)  # type: ignore[attr-defined]
    except ValueError as exc:  # gt perception: the goal picture has no semantic channel
        failures.append(f"perception could not read the goal image ({exc}): scoring without it")
        return []
    ranked = sorted(detections, key=lambda d: image_goal_rank(d, w, h))
    return list(dict.fromkeys(d.category for d in ranked))


def image_goal_rank(detection: Detection, width: int, height: int) -> float:
    """Sort key for detections of an image goal: lower = more likely the goal object.

    GOAT-style goal pictures are taken looking at the goal, so it sits near the image centre; larger
    furniture around it often covers more pixels. Distance of the mask centroid from the centre (in
    half-widths) dominates, with the covered fraction and the confidence as tie-breakers. On embedded
    GOAT houses this names the goal's category first for 8 of 8 image goals, against 2 of 8 when
    ranking by mask area alone.
    """
    ys, xs = np.nonzero(detection.mask)
    if len(xs) == 0:
        return float("inf")
    off_centre = float(np.hypot(xs.mean() - width / 2.0, ys.mean() - height / 2.0)) / (width / 2.0)
    coverage = len(xs) / float(width * height)
    return off_centre - coverage - 0.1 * float(detection.confidence)


class GoalPictureRecognition:
    """Recognising the goal picture among the agent's own observations (perception/image_goal.py).

    ``start`` takes a subtask's instruction (a refused picture is recorded and the agent explores on);
    ``update`` matches the goal picture against the map objects' best views and this step's frames and
    returns the matched object's id once the score reaches the threshold; ``summary`` is what the
    agent reports (AgentReport.image_goal).
    """

    def __init__(self, perception_config: object) -> None:
        from metanav.perception.image_goal import ImageGoalMatcher, matcher_config

        self.enabled = bool(getattr(perception_config, "image_goal_matching", True))
        self.matcher = ImageGoalMatcher(matcher_config(perception_config)) if self.enabled else None
        self.summary: dict[str, object] | None = None

    def start(self, instruction: Instruction, failures: list[str]) -> None:
        self.summary = None
        if self.matcher is None or instruction.goal_type != GoalType.IMAGE:
            if self.matcher is not None:
                self.matcher.set_goal(None)  # forget the last goal picture
            return
        problem = self.matcher.set_goal(instruction.image)
        self.summary = {"score": 0.0, "object_id": None, "accepted": False}
        if problem is not None:
            failures.append(f"image goal refused: {problem}; exploring without matching")
            self.summary["problem"] = problem

    def update(self, objects: list[MapObject], frames: list[Observation]) -> int | None:
        """The matched map object (None below the threshold or without a usable goal picture)."""
        if self.matcher is None or not self.matcher.has_goal or self.summary is None:
            return None
        self.matcher.update(objects, frames)
        accepted = self.matcher.accepted()
        # report the verified match when there is one, else the best evidence of any kind
        best = self.matcher.verified if self.matcher.verified and self.matcher.verified.object_id is not None else self.matcher.best
        if best is not None and best.object_id is not None:
            obj = next((o for o in objects if int(o.object_id) == best.object_id), None)
            self.summary.update(
                score=round(float(best.score), 4), object_id=int(best.object_id), inliers=int(best.inliers),
                colour=round(float(best.colour), 4), source=best.source, accepted=accepted is not None,
            )
            if obj is not None:
                self.summary.update(category=obj.category, centroid=[round(float(v), 3) for v in obj.centroid])
        return None if accepted is None else int(accepted.object_id)  # type: ignore[arg-type]
