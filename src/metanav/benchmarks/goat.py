"""GOAT-Bench loader: ``{split}/content/{scene}.json.gz`` → :class:`~metanav.types.Episode`.

A content file is ``{"episodes": [...], "goals": {...}}``. An episode has ``episode_id, scene_id,
start_position, start_rotation`` (quaternion **x, y, z, w**) and ``tasks``, each one of
``[category, "object", null]``, ``[category, "description", object_id]`` or
``[category, "image", object_id, image_goal_index]``. ``goals`` maps
``f"{basename(scene_id)}_{category}"`` (basename keeps ``.basis.glb``) to the category's instances:
``object_category, object_id, position, view_points[{agent_state{position, rotation}, iou}],
children_object_categories, lang_desc?, image_goals[{position, rotation, hfov, image_dimensions, …}]``.

Behaviour matches GOAT-Bench's own dataset class where it is defined:

* object tasks accept every instance of the category and of its ``children_object_categories``
  (children looked up under the same scene prefix, missing ones skipped); description and image
  tasks accept the one instance named by ``object_id``; image tasks use ``image_goals[index]``;
* description tasks whose ``lang_desc`` has more than 55 words (``split(" ")``) are dropped, as the
  official loader does; an empty ``lang_desc`` is dropped too (there is nothing to tell the agent) —
  both are recorded in ``Episode.info["dropped_subtasks"]``, the rest keep their order; an episode
  left with no task is skipped with a :class:`~metanav.benchmarks.errors.DatasetWarning`;
* when a key is absent the category is looked up by ``object_category`` like the official loader.

Where the official code has accidents we do not copy them: children instances are added once (the
official loop re-extends a shared list per task), and a task naming a missing instance is an error.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from metanav.benchmarks.common import Fields, goal_key, is_json_file, json_files_in, read_json, scene_basename
from metanav.benchmarks.errors import DatasetFormatError, DatasetWarning
from metanav.types import Episode, GoalInstance, GoalType, ImageGoalCamera, Subtask

BENCHMARK = "goat"
MAX_DESCRIPTION_WORDS = 55  # GOAT-Bench's loader keeps descriptions of at most 55 words
TASK_TYPES = ("object", "description", "image")


# --------------------------------------------------------------------------------------------------
# goals
# --------------------------------------------------------------------------------------------------


def _parse_view_points(f: Fields, goal: dict, path: str) -> list[np.ndarray]:
    points = f.list_(f.require(goal, "view_points", path), f"{path}.view_points")
    out = []
    for i, vp in enumerate(points):
        vp_path = f"{path}.view_points[{i}]"
        state = f.dict_(f.require(vp, "agent_state", vp_path), f"{vp_path}.agent_state")
        out.append(f.vector(f.require(state, "position", f"{vp_path}.agent_state"), f"{vp_path}.agent_state.position", 3))
    return out


def _parse_image_goal(f: Fields, ig: Any, path: str) -> ImageGoalCamera:
    ig = f.dict_(ig, path)
    position = f.vector(f.require(ig, "position", path), f"{path}.position", 3)
    rot = f.vector(f.require(ig, "rotation", path), f"{path}.rotation", 4)
    if np.linalg.norm(rot) < 1e-9:
        raise f.error(f"{path}.rotation", "quaternion is zero")
    hfov = f.number(f.require(ig, "hfov", path), f"{path}.hfov")
    if not 0.0 < hfov < 180.0:
        raise f.error(f"{path}.hfov", f"HFOV must lie in (0, 180) degrees, got {hfov}")
    dims = f.require(ig, "image_dimensions", path)
    if not isinstance(dims, list) or len(dims) != 2:
        raise f.error(f"{path}.image_dimensions", "expected [height, width]")
    # habitat-lab sets the goal camera's resolution to image_dimensions, i.e. [height, width]
    height, width = (f.integer(v, f"{path}.image_dimensions[{i}]") for i, v in enumerate(dims))
    if height <= 0 or width <= 0:
        raise f.error(f"{path}.image_dimensions", f"image size must be positive, got {dims}")
    x, y, z, w = rot / np.linalg.norm(rot)

    def optional(key: str) -> float | None:
        return None if ig.get(key) is None else f.number(ig[key], f"{path}.{key}")

    return ImageGoalCamera(
        position=position,
        rotation=np.array([w, x, y, z]),  # files store (x, y, z, w); the project stores (w, x, y, z)
        hfov_deg=hfov,
        width=width,
        height=height,
        frame_coverage=optional("frame_coverage"),
        object_coverage=optional("object_coverage"),
    )


def _parse_goal(f: Fields, goal: Any, path: str) -> GoalInstance:
    goal = f.dict_(goal, path)
    lang = goal.get("lang_desc")
    if lang is not None and not isinstance(lang, str):
        raise f.error(f"{path}.lang_desc", f"expected a string, got {type(lang).__name__}")
    children = goal.get("children_object_categories") or []
    if not isinstance(children, list) or not all(isinstance(c, str) for c in children):
        raise f.error(f"{path}.children_object_categories", "expected a list of category names")
    image_goals = goal.get("image_goals") or []
    if not isinstance(image_goals, list):
        raise f.error(f"{path}.image_goals", "expected a list")
    return GoalInstance(
        object_id=f.ident(goal, "object_id", path),
        category=f.string(goal, "object_category", path),
        position=f.vector(f.require(goal, "position", path), f"{path}.position", 3),
        view_points=_parse_view_points(f, goal, path),
        lang_desc=lang,
        image_goals=[_parse_image_goal(f, ig, f"{path}.image_goals[{i}]") for i, ig in enumerate(image_goals)],
        children_categories=list(children),
    )


def parse_goal_table(f: Fields, table: Any, name: str = "goals") -> dict[str, list[GoalInstance]]:
    """``goals`` / ``goals_by_category`` → key → instances (shared by the GOAT and OVON loaders)."""
    table = f.dict_(table, name)
    out: dict[str, list[GoalInstance]] = {}
    for key, instances in table.items():
        path = f"{name}[{key!r}]"
        out[key] = [_parse_goal(f, g, f"{path}[{i}]") for i, g in enumerate(f.list_(instances, path))]
    return out


def category_instances(
    goals: dict[str, list[GoalInstance]], scene_id: str, category: str, with_children: bool
) -> list[GoalInstance] | None:
    """All instances of ``category`` in a scene (+ its children categories), ``None`` if unknown."""
    found = goals.get(goal_key(scene_id, category))
    if found is None:  # the official GOAT loader matches on object_category, not on the key
        found = next((v for v in goals.values() if v and v[0].category == category), None)
    if found is None:
        return None
    result = list(found)
    if with_children and found:
        seen = {g.object_id for g in result}
        for child in found[0].children_categories:
            for g in goals.get(goal_key(scene_id, child), []):
                if g.object_id not in seen:
                    seen.add(g.object_id)
                    result.append(g)
    return result


# --------------------------------------------------------------------------------------------------
# episodes
# --------------------------------------------------------------------------------------------------


def _parse_task(
    f: Fields, task: Any, path: str, scene_id: str, goals: dict[str, list[GoalInstance]]
) -> tuple[Subtask | None, str | None]:
    """One task → (subtask, None) or (None, reason it is dropped)."""
    if not isinstance(task, list) or len(task) < 3:
        raise f.error(path, "expected [category, type, object_id(, image_index)]")
    category, kind, object_id = task[0], task[1], task[2]
    if not isinstance(category, str):
        raise f.error(f"{path}[0]", f"category must be a string, got {type(category).__name__}")
    if kind not in TASK_TYPES:
        raise f.error(f"{path}[1]", f"task type must be one of {TASK_TYPES}, got {kind!r}")
    instances = category_instances(goals, scene_id, category, with_children=True)
    if not instances:
        raise f.error(path, f"no goals for category {category!r} (key {goal_key(scene_id, category)!r})")
    if kind == "object":
        return Subtask(GoalType.OBJECT, category, instances), None
    if isinstance(object_id, bool) or not isinstance(object_id, (str, int)):
        raise f.error(f"{path}[2]", f"{kind} tasks need an object_id, got {object_id!r}")
    target = next((g for g in instances if g.object_id == str(object_id)), None)
    if target is None:
        raise f.error(f"{path}[2]", f"object {object_id!r} is not among the {category!r} goals")
    if kind == "description":
        if target.lang_desc is None:
            raise f.error(path, f"goal {object_id!r} has no lang_desc for a description task")
        text = target.lang_desc.strip()
        if not text:
            return None, "empty lang_desc"
        if len(target.lang_desc.split(" ")) > MAX_DESCRIPTION_WORDS:
            return None, f"lang_desc longer than {MAX_DESCRIPTION_WORDS} words"
        sub = Subtask(GoalType.DESCRIPTION, category, [target], description=text, target_object_id=target.object_id)
        return sub, None
    if len(task) < 4:
        raise f.error(path, "image tasks need [category, 'image', object_id, image_goal_index]")
    index = f.integer(task[3], f"{path}[3]")
    if not 0 <= index < len(target.image_goals):
        raise f.error(f"{path}[3]", f"image goal index {index} out of range for {object_id!r} ({len(target.image_goals)} images)")
    sub = Subtask(
        GoalType.IMAGE, category, [target], image_goal=target.image_goals[index], target_object_id=target.object_id
    )
    return sub, None


def _parse_episode(
    f0: Fields, ep: Any, index: int, goals: dict[str, list[GoalInstance]], source: str
) -> Episode | None:
    path = f"episodes[{index}]"
    ep = f0.dict_(ep, path)
    f = f0.for_episode(ep.get("episode_id", index))
    episode_id = f.ident(ep, "episode_id", path)
    scene_id = f.string(ep, "scene_id", path)
    start = f.pose_xyzw(
        f.require(ep, "start_position", path), f.require(ep, "start_rotation", path),
        f"{path}.start_position", f"{path}.start_rotation",
    )
    tasks = f.list_(f.require(ep, "tasks", path), f"{path}.tasks")
    subtasks: list[Subtask] = []
    dropped: list[dict[str, Any]] = []
    for t_index, task in enumerate(tasks):
        sub, reason = _parse_task(f, task, f"{path}.tasks[{t_index}]", scene_id, goals)
        if sub is None:
            dropped.append({"task_index": t_index, "category": task[0], "type": task[1], "reason": reason})
        else:
            subtasks.append(sub)
    if not subtasks:
        if not dropped:
            raise f.error(f"{path}.tasks", "no tasks")
        reasons = ", ".join(sorted({str(d["reason"]) for d in dropped}))
        warnings.warn(DatasetWarning(f"{source}: episode {episode_id}: every task dropped ({reasons}); episode skipped"),
                      stacklevel=2)
        return None
    info = {
        "source": source,
        "index_in_file": index,
        "task_indices": [i for i in range(len(tasks)) if i not in {d["task_index"] for d in dropped}],
        "dropped_subtasks": dropped,
    }
    if isinstance(ep.get("scene_dataset_config"), str):
        info["scene_dataset_config"] = ep["scene_dataset_config"]
    return Episode(episode_id, scene_id, BENCHMARK, start, subtasks, info=info)


def parse_goat_content(data: dict, source: str) -> list[Episode]:
    """Parse one GOAT-Bench content file (already loaded JSON) into episodes, in file order."""
    f = Fields(str(source))
    data = f.dict_(data, "<root>")
    episodes = f.list_(f.require(data, "episodes", ""), "episodes")
    goals = parse_goal_table(f, f.require(data, "goals", ""), "goals")
    parsed = (_parse_episode(f, ep, i, goals, str(source)) for i, ep in enumerate(episodes))
    return [ep for ep in parsed if ep is not None]


def goat_files(path: str | os.PathLike[str]) -> list[Path]:
    """The content files a path names: a content file, a ``content/`` folder, a split folder holding one,
    or the split file ``{split}/{split}.json.gz`` beside ``content/`` (it lists no episodes itself)."""
    p = Path(path)
    if is_json_file(p):
        content = p.parent / "content"
        if p.parent.name != "content" and content.is_dir():
            data = read_json(p)  # the split file ({split}/{split}.json.gz) lists no episodes itself
            if isinstance(data, dict) and not data.get("episodes"):
                return json_files_in(content)
        return [p]
    if not p.exists():
        raise FileNotFoundError(f"GOAT-Bench path not found: {p}")
    if p.is_file():
        raise DatasetFormatError(str(p), "not a GOAT-Bench content file: expected <scene>.json.gz or .json "
                                 "(e.g. goat_bench/hm3d/v1/val_unseen/content/<scene>.json.gz) or a split folder")
    if p.is_dir():
        folder = p / "content" if (p / "content").is_dir() else p
        files = json_files_in(folder)
        if files:
            return files
    raise FileNotFoundError(
        f"no GOAT-Bench content files (*.json.gz / *.json) in {p} or {p / 'content'}; "
        "expected e.g. goat_bench/hm3d/v1/val_unseen/content/<scene>.json.gz"
    )


def load_goat(path: str | os.PathLike[str]) -> list[Episode]:
    """Load a GOAT-Bench content file or a whole split folder (files in name order)."""
    episodes: list[Episode] = []
    for file in goat_files(path):
        data = read_json(file)
        if not isinstance(data, dict):
            raise DatasetFormatError(str(file), "expected an object with 'episodes' and 'goals'")
        episodes.extend(parse_goat_content(data, str(file)))
    return episodes


def scene_name(episode: Episode) -> str:
    """Short scene name for reports (``DYehNKdT76V``)."""
    return scene_basename(episode.scene_id).split(".")[0]
