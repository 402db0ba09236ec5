"""HM3D-OVON loader: ``{split}/{split}.json.gz`` + ``{split}/content/{scene}.json.gz`` → episodes.

A content file is ``{"episodes": [...], "goals_by_category": {...}}``. An episode has ``episode_id,
scene_id, start_position, start_rotation`` (quaternion **x, y, z, w**), ``object_category``,
``children_object_categories`` and ``info{geodesic_distance, euclidean_distance}``. Goals live in
``goals_by_category[f"{os.path.basename(scene_id)}_{category}"]`` — the basename keeps
``.basis.glb``, exactly as HM3D-OVON's ``OVONEpisode.goals_key`` builds it; view points carry a
``radius`` we do not need. Success counts the view points of the category and of the episode's
``children_object_categories`` (looked up under the same scene prefix, missing keys skipped, as
HM3D-OVON's distance-to-goal measure does).

The split file itself usually holds no episodes (they are in ``content/``). Splits are ``val_seen``,
``val_seen_synonyms`` and ``val_unseen``; some copies split the last into ``val_unseen_easy`` and
``val_unseen_hard``: asking for ``val_unseen`` in such a copy loads both.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from metanav.benchmarks.common import Fields, goal_key, is_json_file, json_files_in, read_json, scene_stem
from metanav.benchmarks.errors import DatasetFormatError
from metanav.benchmarks.goat import parse_goal_table
from metanav.types import Episode, GoalInstance, GoalType, Subtask

BENCHMARK = "ovon"
SPLITS = ("val_seen", "val_seen_synonyms", "val_unseen", "val_unseen_easy", "val_unseen_hard", "train")
# a split some copies publish in parts, and the parts' names
SPLIT_PARTS = {"val_unseen": ("val_unseen_easy", "val_unseen_hard")}


def _instances(goals: dict[str, list[GoalInstance]], scene_id: str, category: str) -> list[GoalInstance] | None:
    found = goals.get(goal_key(scene_id, category))
    if found is None:  # copies whose keys drop the extension ("TEEsavR23oF_chair")
        found = goals.get(f"{scene_stem(scene_id)}_{category}")
    return found


def _parse_episode(f0: Fields, ep: Any, index: int, goals: dict[str, list[GoalInstance]], source: str) -> Episode:
    path = f"episodes[{index}]"
    ep = f0.dict_(ep, path)
    f = f0.for_episode(ep.get("episode_id", index))
    episode_id = f.ident(ep, "episode_id", path)
    scene_id = f.string(ep, "scene_id", path)
    category = f.string(ep, "object_category", path)
    start = f.pose_xyzw(
        f.require(ep, "start_position", path), f.require(ep, "start_rotation", path),
        f"{path}.start_position", f"{path}.start_rotation",
    )
    children = ep.get("children_object_categories") or []
    if not isinstance(children, list) or not all(isinstance(c, str) for c in children):
        raise f.error(f"{path}.children_object_categories", "expected a list of category names")
    instances = _instances(goals, scene_id, category)
    if not instances:
        raise f.error(f"{path}.object_category", f"no goals under key {goal_key(scene_id, category)!r}")
    accepted = list(instances)
    seen = {g.object_id for g in accepted}
    for child in children:
        for g in _instances(goals, scene_id, child) or []:
            if g.object_id not in seen:
                seen.add(g.object_id)
                accepted.append(g)
    info: dict[str, Any] = {"source": source, "index_in_file": index, "children_categories": list(children)}
    raw_info = ep.get("info")
    if isinstance(raw_info, dict):
        for key in ("geodesic_distance", "euclidean_distance"):
            if raw_info.get(key) is not None:
                info[key] = f.number(raw_info[key], f"{path}.info.{key}")
    if isinstance(ep.get("scene_dataset_config"), str):
        info["scene_dataset_config"] = ep["scene_dataset_config"]
    return Episode(episode_id, scene_id, BENCHMARK, start, [Subtask(GoalType.OBJECT, category, accepted)], info=info)


def parse_ovon(data: dict, source: str) -> list[Episode]:
    """Parse one HM3D-OVON file (a content file, or a split file that holds episodes)."""
    f = Fields(str(source))
    data = f.dict_(data, "<root>")
    episodes = f.list_(f.require(data, "episodes", ""), "episodes")
    if not episodes:
        return []
    goals = parse_goal_table(f, f.require(data, "goals_by_category", ""), "goals_by_category")
    return [_parse_episode(f, ep, i, goals, str(source)) for i, ep in enumerate(episodes)]


def _split_files(folder: Path) -> list[Path]:
    """A split folder: its content files if it has ``content/``, else its own episode file(s)."""
    content = folder / "content"
    if content.is_dir():
        files = json_files_in(content)
        if files:
            return files
    return json_files_in(folder)


def _is_split_folder(folder: Path) -> bool:
    """A folder with ``content/`` or a ``{name}.json(.gz)`` episode file of its own name."""
    if not folder.is_dir():
        return False
    own = (folder / f"{folder.name}{suffix}" for suffix in (".json.gz", ".json"))
    return (folder / "content").is_dir() or any(is_json_file(p) for p in own)


def _split_name(folder: Path) -> str:
    """The folder's split: its name, or (for a folder named otherwise) the one split file it holds."""
    if folder.name in SPLITS:
        return folder.name
    own = [p.name.split(".")[0] for p in json_files_in(folder)]
    named = [n for n in own if n in SPLITS]
    return named[0] if len(named) == 1 else folder.name


def _resolve(path: Path, split: str | None) -> list[tuple[str, Path]]:
    """(split name, folder or file) pairs that ``path`` and ``split`` name."""
    if is_json_file(path):
        return [(split or path.name.split(".")[0], path)]
    if path.is_file():
        raise DatasetFormatError(str(path), "not an HM3D-OVON split file: expected <split>.json.gz or .json, "
                                 "or a split folder (e.g. hm3d-ovon/val_seen)")
    if not path.is_dir():
        parts = SPLIT_PARTS.get(path.name, ())
        if parts and all(_is_split_folder(path.parent / part) for part in parts):
            return [(part, path.parent / part) for part in parts]  # ".../val_unseen" in an easy/hard copy
        raise FileNotFoundError(f"HM3D-OVON path not found: {path}")
    if _is_split_folder(path):
        return [(_split_name(path), path)]
    present = sorted(p.name for p in path.iterdir() if _is_split_folder(p))
    if split is None:
        if len(present) == 1:
            return [(present[0], path / present[0])]
        if not present:
            raise FileNotFoundError(
                f"{path} holds no HM3D-OVON split (a folder with content/<scene>.json.gz, or a <split>.json.gz "
                "file); expected e.g. hm3d-ovon/val_seen")
        raise FileNotFoundError(
            f"{path} holds several HM3D-OVON splits ({', '.join(present)}): give one split's folder "
            f"(e.g. {path / present[0]}), or --split NAME to dataset-info"
        )
    if _is_split_folder(path / split):
        return [(split, path / split)]
    parts = SPLIT_PARTS.get(split, ())
    if parts and all(_is_split_folder(path / part) for part in parts):
        return [(part, path / part) for part in parts]
    raise FileNotFoundError(f"split {split!r} not found in {path} (present: {', '.join(present) or 'none'})")


def ovon_files(path: str | os.PathLike[str], split: str | None = None) -> list[tuple[str, Path]]:
    """(split name, episode file) pairs a path names, in a deterministic order.

    A split file with no episodes of its own stands for the ``content/`` folder beside it.
    """
    out: list[tuple[str, Path]] = []
    for split_name, target in _resolve(Path(path), split):
        files = [target] if target.is_file() else _split_files(target)
        if target.is_file() and target.parent.joinpath("content").is_dir():
            data = read_json(target)
            if isinstance(data, dict) and not data.get("episodes"):
                files = json_files_in(target.parent / "content")
        if not files:
            raise FileNotFoundError(f"no HM3D-OVON episode files in {target}")
        out.extend((split_name, f) for f in files)
    return out


def load_ovon_file(file: Path, split_name: str) -> list[Episode]:
    data = read_json(file)
    if not isinstance(data, dict):
        raise DatasetFormatError(str(file), "expected an object with 'episodes' and 'goals_by_category'")
    episodes = parse_ovon(data, str(file))
    for ep in episodes:
        ep.info["split"] = split_name
    return episodes


def load_ovon(path: str | os.PathLike[str], split: str | None = None) -> list[Episode]:
    """Load HM3D-OVON episodes from a file, a split folder, or a root folder plus ``split``.

    ``split="val_unseen"`` (or a path ending in ``val_unseen``) also accepts copies that name it
    ``val_unseen_easy`` + ``val_unseen_hard``; each episode's ``info["split"]`` says which folder it
    came from.
    """
    episodes: list[Episode] = []
    for split_name, file in ovon_files(path, split):
        episodes.extend(load_ovon_file(file, split_name))
    return episodes
