"""D1 per-update CPU cost by stage, this checkout against a reference checkout, on recorded updates.

Three steps, all from this one script:

1. ``record``: run a real ``metanav eval`` in this process with ``SpatialMemory.update`` wrapped, and
   write every update's views (RGB, depth, intrinsics, poses) and detections, and where the agent
   reset its map, to one compressed ``.npz`` (no pickles).
2. ``replay``: feed those updates to ``SpatialMemory`` of whatever ``metanav`` is importable (the
   checkout comes from ``PYTHONPATH``) and, after each, read the map as the agent does (objects with
   descriptions, frontiers, every frontier's context, unknown volume, the snapshot's grids). Prints
   JSON: per update a digest of everything read (bit-exact array bytes) and CPU ms per stage.
3. default: record once (unless the file exists), replay it through this checkout and the reference
   in subprocesses, alternating passes so both see the same machine load, and print both tables
   and whether every update's digest is equal.

    git worktree add --detach /tmp/metanav-d1-ref 0f25916     # once: the commit before the D1 second pass
    .venv/bin/python bench/bench_d1.py [--ref /tmp/metanav-d1-ref] [--passes 2]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

STAGES = ("projection", "fusion", "navmap", "frontiers", "semantic")
DEFAULT_DATA = Path("/tmp/metanav-d1-updates.npz")


# --- recording -----------------------------------------------------------------------------------
def record(data: Path, episodes: int, seed: int, max_steps: int) -> None:
    """Run an evaluation with ``SpatialMemory.update`` and ``reset`` wrapped; save what they got."""
    from metanav import cli
    from metanav.mapping import SpatialMemory

    views: list[dict] = []
    dets: list[dict] = []
    resets: list[bool] = []
    state = {"memory": None, "reset": True}
    original_update, original_reset = SpatialMemory.update, SpatialMemory.reset

    def reset(self: SpatialMemory) -> None:
        state["reset"] = True
        original_reset(self)

    def update(self: SpatialMemory, observations: list, detections: list | None = None) -> None:
        if state["memory"] is not self:
            state["memory"], state["reset"] = self, True
        resets.append(bool(state["reset"]))
        state["reset"] = False
        for n, obs in enumerate(observations):
            k = obs.intrinsics
            views.append({
                "rgb": obs.rgb.copy(), "depth": np.asarray(obs.depth, dtype=np.float32).copy(),
                "intr": np.array([k.width, k.height, k.fx, k.fy, k.cx, k.cy], dtype=np.float64),
                "camera_pose": np.asarray(obs.camera_pose, dtype=np.float64).copy(),
                "position": obs.agent_pose.position.copy(), "rotation": obs.agent_pose.rotation.copy(),
                "step": int(obs.step), "view_index": int(obs.view_index), "update": len(resets) - 1,
            })
            for det in (detections[n] if detections is not None else []):
                dets.append({"mask": det.mask.copy(), "bbox": np.array(det.bbox, dtype=np.int64),
                                 "confidence": float(det.confidence), "category": det.category, "view": len(views) - 1})
        original_update(self, observations, detections)

    SpatialMemory.update, SpatialMemory.reset = update, reset  # type: ignore[method-assign]
    with tempfile.TemporaryDirectory() as out:
        code = cli.main(["eval", "--benchmark", "goat", "--episodes", str(episodes), "--seed", str(seed),
                         "--workers", "1", "--no-progress", "--out", out, "eval.pictures=0", "eval.videos=0",
                         "eval.plots=false", f"agent.max_steps={max_steps}"])
    if code != 0:
        raise SystemExit(f"the recording run failed (exit {code})")
    shape = views[0]["depth"].shape
    arrays = {key: np.stack([v[key] for v in views]) for key in views[0]}
    arrays["resets"] = np.array(resets, dtype=bool)
    arrays["det_mask"] = np.stack([np.packbits(d["mask"].ravel()) for d in dets]) if dets else np.zeros((0, 1), np.uint8)
    arrays["det_shape"] = np.array(shape, dtype=np.int64)
    arrays["det_bbox"] = np.array([d["bbox"] for d in dets], dtype=np.int64).reshape(-1, 4)
    arrays["det_confidence"] = np.array([d["confidence"] for d in dets], dtype=np.float64)
    arrays["det_category"] = np.array([d["category"] for d in dets], dtype=np.str_)
    arrays["det_view"] = np.array([d["view"] for d in dets], dtype=np.int64)
    data.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(data, **arrays)
    print(f"recorded {len(resets)} updates, {len(views)} views, {len(dets)} detections → {data}", file=sys.stderr)


# --- replaying -----------------------------------------------------------------------------------
class RecordedUpdates:
    """The recorded updates, built one at a time (all masks unpacked at once would not fit)."""

    def __init__(self, data: Path) -> None:
        z = np.load(data, allow_pickle=False)
        self.arrays = {key: z[key] for key in z.files}
        self.resets = self.arrays["resets"]

    def __len__(self) -> int:
        return len(self.resets)

    def __getitem__(self, u: int) -> tuple[bool, list, list]:
        """(reset before it, observations, detections per observation) of update ``u``."""
        from metanav.types import CameraIntrinsics, Detection, Observation, Pose

        z = self.arrays
        h, w = (int(v) for v in z["det_shape"])
        observations, per_view = [], []
        for n in np.nonzero(z["update"] == u)[0]:
            wid, hei, fx, fy, cx, cy = z["intr"][n]
            observations.append(Observation(
                z["rgb"][n], z["depth"][n], CameraIntrinsics(int(wid), int(hei), fx, fy, cx, cy), z["camera_pose"][n],
                Pose(z["position"][n], z["rotation"][n]), step=int(z["step"][n]), view_index=int(z["view_index"][n]),
            ))
            per_view.append([
                Detection(str(z["det_category"][d]), float(z["det_confidence"][d]),
                          np.unpackbits(z["det_mask"][d], count=h * w).reshape(h, w).astype(bool),
                          tuple(int(v) for v in z["det_bbox"][d]))
                for d in np.nonzero(z["det_view"] == n)[0]
            ])
        return bool(self.resets[u]), observations, per_view


def _digest_map(memory, hasher: hashlib._Hash) -> None:
    """Everything the agent reads after an update, into ``hasher`` (array bytes, bit-exact)."""

    def put(*values: object) -> None:
        for v in values:
            if isinstance(v, np.ndarray):
                hasher.update(str((v.dtype, v.shape)).encode())
                hasher.update(np.ascontiguousarray(v).tobytes())
            elif v is None:
                hasher.update(b"None")
            else:
                hasher.update(repr(v).encode())

    for o in memory.objects():
        put(o.object_id, o.category, o.confidence, o.centroid, o.bbox_min, o.bbox_max, o.num_points,
            o.num_detections, sorted(o.category_votes.items()), o.mean_color, o.best_view, o.first_seen_step,
            o.last_seen_step, o.description, memory.describe_object(o))
    frontiers = memory.frontiers()
    for f in frontiers:
        put(f.region_id, f.centroid, f.extent_min, f.extent_max, f.num_voxels, f.approach_point, f.view,
            f.first_seen_step, f.last_seen_step, [o.object_id for o in memory.frontier_context(f)])
    put(memory.unknown_volume_m3(), memory.floor_y)
    nav = memory.navmap
    put(nav.explored, nav.obstacle, nav.navigable, nav.inflated, nav.origin_xz, nav.floor_y)
    snap = memory.snapshot()
    put(snap.occupancy, snap.origin_xz, snap.resolution_m, len(snap.frontiers), len(snap.objects))


def replay(data: Path) -> None:
    """Replay the recorded updates through this ``metanav``; print digests and CPU ms as JSON."""
    from metanav.mapping import MappingConfig, SpatialMemory

    updates = RecordedUpdates(data)
    memory = SpatialMemory(MappingConfig())
    _, first, first_dets = updates[0]
    memory.update(first, first_dets)  # warm-up: numba cache loads, not counted
    digests, cpu = [], {k: [] for k in (*STAGES, "update", "reads")}
    for u in range(len(updates)):
        reset, observations, detections = updates[u]
        if reset:
            memory.reset()
        memory.update(observations, detections)
        for k in STAGES:
            cpu[k].append(memory.cpu_timings_ms[k])
        cpu["update"].append(memory.cpu_timings_ms["total"])
        t0 = time.thread_time()
        hasher = hashlib.sha256()
        memory.objects()
        for f in memory.frontiers():
            memory.frontier_context(f)
        memory.snapshot()
        cpu["reads"].append((time.thread_time() - t0) * 1000.0)
        _digest_map(memory, hasher)
        digests.append(hasher.hexdigest())
    print(json.dumps({"digests": digests, "cpu_ms": cpu}))


# --- comparing -----------------------------------------------------------------------------------
def run_replay(tree: Path, data: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "replay", "--data", str(data)],
                         env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"replay in {tree} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("mode", nargs="?", choices=("compare", "record", "replay"), default="compare")
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help="recorded updates (.npz)")
    parser.add_argument("--ref", type=Path, default=Path("/tmp/metanav-d1-ref"), help="reference checkout")
    parser.add_argument("--passes", type=int, default=2, help="replays per checkout, alternating")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--max-steps", type=int, default=20)
    args = parser.parse_args()
    if args.mode == "record":
        record(args.data, args.episodes, args.seed, args.max_steps)
        return
    if args.mode == "replay":
        replay(args.data)
        return
    here = Path(__file__).resolve().parents[1]
    if not args.data.exists():
        record(args.data, args.episodes, args.seed, args.max_steps)
    trees = {"this checkout": here}
    if (args.ref / "src" / "metanav").is_dir():
        trees["reference"] = args.ref
    else:
        print(f"no reference checkout at {args.ref}: make one with `git worktree add --detach {args.ref} 0f25916`; "
              "this checkout alone")
    runs: dict[str, list[dict]] = {name: [] for name in trees}
    load = [os.getloadavg()[0]]
    for _ in range(args.passes):
        for name, tree in trees.items():
            runs[name].append(run_replay(tree, args.data))
            load.append(os.getloadavg()[0])
    n_updates = len(runs["this checkout"][0]["digests"])
    print(f"{n_updates} recorded updates ({args.data}); mean CPU ms per update over {args.passes} passes "
          f"(median of the passes' means)")
    keys = (*STAGES, "update", "reads")
    print(f"{'stage':<28}" + "".join(f"{name:>16}" for name in trees) + ("     ratio" if len(trees) == 2 else ""))
    for key in (*keys, "update + reads"):
        vals = []
        for name in trees:
            means = [statistics.fmean(r["cpu_ms"]["update"]) + statistics.fmean(r["cpu_ms"]["reads"])
                     if key == "update + reads" else statistics.fmean(r["cpu_ms"][key]) for r in runs[name]]
            vals.append(statistics.median(means))
        ratio = f"{vals[1] / vals[0]:>9.2f}×" if len(vals) == 2 and vals[0] > 0 else ""
        print(f"{key:<28}" + "".join(f"{v:>16.2f}" for v in vals) + ratio)
    if len(trees) == 2:
        mine, ref = runs["this checkout"][0]["digests"], runs["reference"][0]["digests"]
        differ = [n for n, (a, b) in enumerate(zip(mine, ref)) if a != b]
        print(f"map after every update identical to the reference's: {not differ and len(mine) == len(ref)}"
              + (f" (first differing update: {differ[0]})" if differ else ""))
    stable = all(r["digests"] == runs[name][0]["digests"] for name in trees for r in runs[name])
    print(f"replays of one checkout agree with each other: {stable}")
    print(f"load average (1 min) during the runs: {min(load):.1f}–{max(load):.1f} (2 shared cores)")


if __name__ == "__main__":
    main()
