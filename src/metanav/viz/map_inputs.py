"""What an episode map is drawn from, kept on disk when drawing it failed, so it can be drawn later.

The episode map (:func:`metanav.viz.topdown.draw_episode_map`) needs three things the records do not
hold: the agent's final map (occupancy, frontiers, objects), the house's floor plan and the goals.
When the drawer fails inside a run, the worker saves them as ``pictures/<stem>_map_inputs.npz``
(NumPy arrays plus one JSON text, no pickles); ``metanav view RUN --rebuild`` draws every such map
with the code installed then and removes the inputs of those it drew.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from metanav.agent.base import MapSnapshot
from metanav.types import Episode, FrontierRegion, GoalInstance, GoalType, MapObject, Pose, Subtask
from metanav.viz.topdown import FloorPlan

SUFFIX = "_map_inputs.npz"


def inputs_name(stem: str) -> str:
    """``<stem>_map_inputs.npz``: beside the map it stands in for."""
    return f"{stem}{SUFFIX}"


def _vector(values: Any) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=np.float64).reshape(-1)]


def _describe(episode: Episode, snapshot: MapSnapshot | None, floor_plan: FloorPlan | None) -> dict[str, Any]:
    """The JSON part: ids, goals, frontiers, objects and the two grids' placement."""
    return {
        "episode_id": str(episode.episode_id),
        "scene_id": str(episode.scene_id),
        "benchmark": str(episode.benchmark),
        "subtasks": [{
            "goal_type": getattr(s.goal_type, "value", str(s.goal_type)),
            "category": str(s.category),
            "goals": [{"position": _vector(g.position), "view_points": [_vector(v) for v in g.view_points]}
                      for g in s.goals],
        } for s in episode.subtasks],
        "snapshot": None if snapshot is None else {
            "origin_xz": _vector(snapshot.origin_xz),
            "resolution_m": float(snapshot.resolution_m),
            "frontiers": [{"id": int(f.region_id), "centroid": _vector(f.centroid), "min": _vector(f.extent_min),
                           "max": _vector(f.extent_max)} for f in snapshot.frontiers],
            "objects": [{"id": int(o.object_id), "category": str(o.category), "centroid": _vector(o.centroid)}
                        for o in snapshot.objects],
        },
        "floor_plan": None if floor_plan is None else {"origin_xz": _vector(floor_plan[1]), "resolution_m": float(floor_plan[2])},
    }


def save_map_inputs(path: Path, episode: Episode, snapshot: MapSnapshot | None, floor_plan: FloorPlan | None) -> Path:
    """Write the map's inputs to ``path`` (a ``.npz``); raises when they cannot be stored as plain arrays."""
    arrays: dict[str, np.ndarray] = {"meta": np.array(json.dumps(_describe(episode, snapshot, floor_plan), allow_nan=True))}
    if snapshot is not None and snapshot.occupancy is not None:
        arrays["occupancy"] = np.asarray(snapshot.occupancy)
    if floor_plan is not None:
        arrays["floor_plan"] = np.asarray(floor_plan[0])
    for name, array in arrays.items():
        if array.dtype == object:
            raise TypeError(f"the map's {name} holds Python objects, not numbers: nothing to store")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return path


def _episode(meta: dict[str, Any]) -> Episode:
    subtasks = []
    for k, s in enumerate(meta["subtasks"]):
        goals = [GoalInstance(object_id=f"goal{k}", category=s["category"], position=np.asarray(g["position"]),
                              view_points=[np.asarray(v) for v in g["view_points"]]) for g in s["goals"]]
        subtasks.append(Subtask(goal_type=GoalType(s["goal_type"]), category=s["category"], goals=goals))
    return Episode(episode_id=meta["episode_id"], scene_id=meta["scene_id"], benchmark=meta["benchmark"],
                   start=Pose.from_yaw([0.0, 0.0, 0.0], 0.0), subtasks=subtasks)


def _snapshot(meta: dict[str, Any] | None, occupancy: np.ndarray | None) -> MapSnapshot | None:
    if meta is None:
        return None
    frontiers = [FrontierRegion(region_id=f["id"], centroid=np.asarray(f["centroid"]), extent_min=np.asarray(f["min"]),
                                extent_max=np.asarray(f["max"]), num_voxels=0, approach_point=np.asarray(f["centroid"]))
                 for f in meta["frontiers"]]
    objects = [MapObject(object_id=o["id"], category=o["category"], confidence=1.0, centroid=np.asarray(o["centroid"]),
                         bbox_min=np.asarray(o["centroid"]), bbox_max=np.asarray(o["centroid"])) for o in meta["objects"]]
    origin = meta["origin_xz"]
    return MapSnapshot(frontiers=frontiers, objects=objects, occupancy=occupancy, origin_xz=(origin[0], origin[1]),
                       resolution_m=meta["resolution_m"])


def load_map_inputs(path: Path) -> tuple[Episode, MapSnapshot | None, FloorPlan | None]:
    """The episode (ids and goals), the agent's map and the floor plan saved by :func:`save_map_inputs`.

    Raises ``ValueError`` naming the file when it is not such a file (corrupt, cut off, foreign)."""
    try:
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            occupancy = np.array(data["occupancy"]) if "occupancy" in data.files else None
            plan_image = np.array(data["floor_plan"]) if "floor_plan" in data.files else None
        plan_meta = meta["floor_plan"]
        plan = None if plan_meta is None or plan_image is None else (
            plan_image, (plan_meta["origin_xz"][0], plan_meta["origin_xz"][1]), plan_meta["resolution_m"])
        return _episode(meta), _snapshot(meta["snapshot"], occupancy), plan
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        raise ValueError(f"{Path(path).name} is not a readable map-inputs file ({type(exc).__name__}: {exc})") from None


def redraw_saved_maps(run_dir: Path) -> list[str]:
    """Draw every episode map whose inputs a run saved, from them and the episode's records; one
    line per map (drawn, or why not). Inputs are removed once their map is drawn, kept otherwise."""
    from metanav.evaluation.run import rundir
    from metanav.evaluation.run.optional_outputs import OutputGuard
    from metanav.viz import files
    from metanav.viz.html.run_page import read_records
    from metanav.viz.topdown import draw_episode_map

    pictures = Path(run_dir) / rundir.PICTURES_DIR
    saved = sorted(pictures.glob(f"*{SUFFIX}")) if pictures.is_dir() else []
    if not saved:
        return []
    records, _ = read_records(Path(run_dir) / rundir.EPISODES_FILE)
    by_stem: dict[str, list[Any]] = {}
    for rec in sorted(records, key=lambda r: (r.episode_index, r.subtask_index)):
        by_stem.setdefault(files.stem_for(rec.episode_index, rec.scene_id, rec.episode_id), []).append(rec)
    lines = []
    for inputs in saved:
        stem = inputs.name[: -len(SUFFIX)]
        target = pictures / files.map_name(stem)
        if stem not in by_stem:
            lines.append(f"{inputs.name}: its episode has no records in {rundir.EPISODES_FILE}; left as it is")
            continue
        def draw(inputs: Path = inputs, target: Path = target, stem: str = stem) -> Path:
            episode, snapshot, plan = load_map_inputs(inputs)
            return draw_episode_map(target, episode, by_stem[stem], snapshot, floor_plan=plan)

        guard = OutputGuard(stream=io.StringIO())  # reported below, in this function's own line
        drawn = guard.attempt("episode map", draw)
        if drawn is None:
            lines.append(f"{target.name} still cannot be drawn: {guard.failures[0].error}")
            continue
        inputs.unlink()
        lines.append(f"drew {rundir.PICTURES_DIR}/{target.name}")
    return lines

