"""Image-goal matcher on generated houses: does instance A's goal picture match A's crops above the
threshold and a same-category instance B's below it?

For every category with two or more reachable instances in a house, the goal picture of A (its first
GOAT-style image goal) is matched against the crop an agent would store for A and for B (the view
from the instance's best view point with the default sensor, the instance's box plus 1/8 padding,
downscaled to the map's best-view size — the same crop rule as ``mapping/semantic_map.py``).
Printed: the pair rate under the two acceptance rules of ``ImageGoalMatcher.accepted`` — verified
(score ≥ threshold with ≥ min_inliers RANSAC inliers) and ranking (score ≥ strong_threshold and ≥ margin
above the other instance; B alone must stay below the floor) — the A-above and B-below rates at a
range of thresholds (for tuning: development seeds only), and the time per crop match.

Then the goal-camera relocalisation (perception/goal_pose.py): keyframes from random navigable points
stand in for an explored house, and for every image goal the rate at which a PnP pose is found and its
central ray names the goal instance (``--skip-pairs`` prints only these).

Run: ``.venv/bin/python bench/bench_image_goal.py [--seeds 1000 1001 …] [--features sift] [--points 120]``.
Development seeds only (the seed-1000 family); never tune on report seeds.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from metanav.config import load_config
from metanav.envs.config import check_sensor
from metanav.geometry import camera_to_world
from metanav.perception.image_goal import ImageGoalConfig, ImageGoalMatcher
from metanav.sim.episodes import _Goals
from metanav.sim.goals import render_image_goal
from metanav.sim.world import world_for_config

DEV_SEEDS = (1000, 1001, 1002, 1003)


@dataclass
class Pair:
    category: str
    goal: np.ndarray  # goal picture of A
    crop_a: np.ndarray
    crop_b: np.ndarray


def agent_crop(world, config, obj, view_point) -> np.ndarray | None:
    """What the map would store as the object's best view from this view point."""
    s = config.sensor
    k = check_sensor(s)
    t = camera_to_world(view_point.position, view_point.rotation_wxyz, float(s.height_m), float(s.tilt_deg))
    rgb, _, inst = world.renderer.render(t, k, float(s.max_depth_m))
    ys, xs = np.nonzero(inst == obj.instance_id)
    if len(xs) < 30:
        return None
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    pad_x, pad_y = max(2, (x1 - x0) // 8), max(2, (y1 - y0) // 8)
    h, w = inst.shape
    crop = rgb[max(0, y0 - pad_y): min(h, y1 + pad_y), max(0, x0 - pad_x): min(w, x1 + pad_x)]
    side = int(config.mapping.best_view_size)
    if max(crop.shape[:2]) > side:
        from skimage.transform import resize

        scale = side / max(crop.shape[:2])
        shape = (max(1, round(crop.shape[0] * scale)), max(1, round(crop.shape[1] * scale)))
        crop = (resize(crop, shape, anti_aliasing=True, preserve_range=True)).astype(np.uint8)
    return crop


def instance_pairs(seed: int, config, max_pairs: int = 40) -> list[Pair]:
    """(goal picture of A, crop of A, crop of B) for same-category instances A ≠ B of one house."""
    world = world_for_config(seed, config)
    goals = _Goals(world, config)
    pairs: list[Pair] = []
    for category, objs in goals.valid().items():
        usable = []
        for obj in objs:
            cams = goals.image_goals(obj)
            vps = goals.view_points(obj)
            crop = agent_crop(world, config, obj, vps[0]) if vps else None
            if cams and crop is not None:
                usable.append((obj, cams[0], crop))
        for i, (a, cam, crop_a) in enumerate(usable):
            for j, (b, _, crop_b) in enumerate(usable):
                if i != j and len(pairs) < max_pairs:
                    pairs.append(Pair(category, render_image_goal(world, cam)[0], crop_a, crop_b))
    return pairs


def pair_scores(pairs: list[Pair], config: ImageGoalConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Scores and RANSAC inliers of A's goal vs A's crop and vs B's crop, and ms per crop match."""
    matcher = ImageGoalMatcher(config)
    sa, sb, na, nb, t = [], [], [], [], 0.0
    for p in pairs:
        problem = matcher.set_goal(p.goal)
        if problem:
            raise ValueError(problem)
        t0 = time.perf_counter()
        ea, eb = matcher.match_crop(p.crop_a), matcher.match_crop(p.crop_b)
        t += time.perf_counter() - t0
        sa.append(ea.score)
        sb.append(eb.score)
        na.append(ea.inliers)
        nb.append(eb.inliers)
    return np.array(sa), np.array(sb), np.array(na), np.array(nb), 1000.0 * t / max(1, 2 * len(pairs))


def report(pairs: list[Pair], cfg: ImageGoalConfig, label: str) -> None:
    """Print the rates: by score alone, and by the matcher's acceptance rule (score and inliers)."""
    sa, sb, na, nb, ms = pair_scores(pairs, cfg)
    thr, k = cfg.threshold, cfg.min_inliers
    acc_a, acc_b = (sa >= thr) & (na >= k), (sb >= thr) & (nb >= k)
    print(f"{len(pairs)} ordered same-category pairs from {label}, features {cfg.features}, {ms:.1f} ms per crop match")
    print(f"  acceptance rule (score >= {thr:.2f} and >= {k} inliers): pair rate (A accepted, B not) "
          f"{np.mean(acc_a & ~acc_b):.2f}, A accepted {np.mean(acc_a):.2f}, B not accepted {np.mean(~acc_b):.2f}")
    floor, margin = cfg.strong_threshold, cfg.margin
    ranked_a, alone_b = (sa >= floor) & (sa - sb >= margin), sb >= floor
    print(f"  ranking rule (score >= {floor:.2f} and >= {margin:.2f} above the other): pair rate (A named over B, "
          f"B below the floor alone) {np.mean(ranked_a & ~alone_b):.2f}, A named {np.mean(ranked_a):.2f}, "
          f"B above the floor alone {np.mean(alone_b):.2f}")
    print(f"  score alone: A > B {np.mean(sa > sb):.2f}; pair rate (A >= thr > B) {np.mean((sa >= thr) & (sb < thr)):.2f}")
    print("  threshold  pair-rate(score alone)  A-above  B-below")
    for t in np.arange(0.2, 0.75, 0.05):
        print(f"    {t:5.2f}     {np.mean((sa >= t) & (sb < t)):.2f}      {np.mean(sa >= t):.2f}     {np.mean(sb < t):.2f}")
    print(f"  median score A {np.median(sa):.3f} B {np.median(sb):.3f}; median inliers A {np.median(na):.0f} B {np.median(nb):.0f}")


def relocalisation(seeds: list[int], config, points: int, min_inliers: int) -> None:
    """Goal-camera relocalisation (perception/goal_pose.py): keyframes from ``points`` random navigable
    points × 3 views (agent height, tilt and HFOV, random headings) stand in for an explored house; per
    image goal (each object's first), is a pose found, and does its central ray name the goal instance
    among the house's boxes? Also the time per view offered to the keyframes and per goal matched."""
    from metanav.geometry import quat_from_yaw
    from metanav.mapping.keyframes import KeyframeMemory
    from metanav.perception.goal_pose import GoalPoseConfig, GoalPoseEstimator
    from metanav.types import CameraIntrinsics, MapObject, Observation, Pose

    s = config.sensor
    k = check_sensor(s)
    goals_n = found = right = 0
    t_kf = t_match = 0.0
    n_kf = 0
    for seed in seeds:
        world = world_for_config(seed, config)
        goals = _Goals(world, config)
        rng = np.random.default_rng(seed)
        memory = KeyframeMemory()
        pts = world.navmap.navigable_points()
        for i, p in enumerate(pts[rng.permutation(len(pts))[:points]]):
            yaw0 = float(rng.uniform(0, 2 * np.pi))
            for v in range(3):
                yaw = yaw0 + v * 2 * np.pi / 3
                t = camera_to_world(p, quat_from_yaw(yaw), float(s.height_m), float(s.tilt_deg))
                rgb, depth, _ = world.renderer.render(t, k, float(s.max_depth_m))
                t0 = time.perf_counter()
                memory.add(Observation(rgb=rgb, depth=depth, intrinsics=k, camera_pose=t, agent_pose=Pose.from_yaw(p, yaw), step=i))
                t_kf += time.perf_counter() - t0
                n_kf += 1
        boxes = [MapObject(o.instance_id, o.category, 0.9, np.asarray(o.position, float), np.asarray(o.aabb.lo, float),
                           np.asarray(o.aabb.hi, float)) for o in world.house.objects]
        for objs in goals.valid().values():
            for obj in objs:
                cams = goals.image_goals(obj)
                if not cams:
                    continue
                cam = cams[0]
                est = GoalPoseEstimator(GoalPoseConfig(min_inliers=min_inliers))
                t0 = time.perf_counter()
                est.set_goal(render_image_goal(world, cam)[0], CameraIntrinsics.from_hfov(cam.width, cam.height, cam.hfov_deg))
                pose = est.match(memory)
                t_match += time.perf_counter() - t0
                goals_n += 1
                if pose is not None:
                    found += 1
                    right += est.object_on_ray(boxes) == obj.instance_id
        print(f"  seed {seed}: {len(memory)} keyframes")
    print(f"goal-camera relocalisation, seeds {seeds}, {points} points x 3 views, min_inliers {min_inliers}: "
          f"{goals_n} image goals, pose found {found} ({found / max(1, goals_n):.2f}), ray names the goal "
          f"instance {right} ({right / max(1, goals_n):.2f} of goals, {right / max(1, found):.2f} of poses)")
    print(f"  {1000 * t_kf / max(1, n_kf):.1f} ms per view offered to the keyframes, "
          f"{1000 * t_match / max(1, goals_n):.0f} ms per goal matched against all keyframes")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0], allow_abbrev=False)
    ap.add_argument("--seeds", type=int, nargs="+", default=list(DEV_SEEDS))
    ap.add_argument("--features", default=ImageGoalConfig().features)
    ap.add_argument("--points", type=int, default=120, help="navigable points whose views form the keyframes")
    ap.add_argument("--min-inliers", type=int, default=12)
    ap.add_argument("--skip-pairs", action="store_true", help="only the relocalisation figures")
    args = ap.parse_args()
    config = load_config("fast")
    if not args.skip_pairs:
        pairs = [p for seed in args.seeds for p in instance_pairs(seed, config)]
        report(pairs, ImageGoalConfig(features=args.features), f"seeds {args.seeds}")
    relocalisation(args.seeds, config, args.points, args.min_inliers)


if __name__ == "__main__":
    main()
