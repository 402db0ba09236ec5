"""A-EQA loader: OpenEQA questions + the 184-question subset + start poses → episodes.

Sources, as published:

* OpenEQA ``data/open-eqa-v0.json``: a list of ``{question, answer, category, question_id,
  episode_history, extra_answers?}`` (1,636 questions; ``episode_history`` like
  ``"hm3d-v0/000-hm3d-BFRyYbPCCPE"``); no start pose.
* OpenEQA ``assets/open-eqa-v0-184-questions.json``: the 184 ``question_id`` s that make up A-EQA.
* 3D-Mem's ``data/aeqa_questions-184.json``: the same 184 questions with ``episode_history`` as the
  HM3D folder (``"00826-BFRyYbPCCPE"``), a start ``position`` and ``rotation`` in **(w, x, y, z)**
  order (3D-Mem builds ``quaternion.quaternion(*rotation)``), ``object_id`` and ``class``.

Embedded episodes (``metanav.sim.episodes``) use 3D-Mem's shape plus two optional fields: ``scene_id`` (an
``"embedded/seed-00042"`` id) and ``reference_path_length`` (metres, for LLM-SPL). The real files lack
the latter, so their ``Episode.reference_path_length`` is ``None`` unless ``path_lengths`` gives it.

Scene ids: an HM3D folder name ``NNNNN-XXXXXXXXXXX`` becomes habitat's
``hm3d/{train|val}/NNNNN-X/X.basis.glb`` (3D-Mem: folders numbered below 800 are in ``train``), the
same shape GOAT-Bench's ``scene_id`` has, so one scene resolver serves every benchmark.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from metanav.benchmarks.common import Fields, is_json_file, read_json
from metanav.benchmarks.errors import DatasetFormatError
from metanav.types import Episode, GoalType, Subtask

BENCHMARK = "eqa"
HM3D_FOLDER = re.compile(r"^(?P<num>\d{5})-(?P<code>[A-Za-z0-9]{11})$")
OPENEQA_HM3D = re.compile(r"^hm3d-v0/\d+-hm3d-(?P<code>[A-Za-z0-9]{11})$")
# file names as the sources publish them (used when a folder is given)
AEQA_3DMEM_FILE = "aeqa_questions-184.json"
OPENEQA_FILE = "open-eqa-v0.json"
OPENEQA_SUBSET_FILE = "open-eqa-v0-184-questions.json"


def hm3d_scene_id(folder: str) -> str:
    """``"00826-BFRyYbPCCPE"`` → ``"hm3d/val/00826-BFRyYbPCCPE/BFRyYbPCCPE.basis.glb"``."""
    m = HM3D_FOLDER.match(folder)
    if m is None:
        raise ValueError(f"not an HM3D scene folder name (NNNNN-XXXXXXXXXXX): {folder!r}")
    split = "train" if int(m["num"]) < 800 else "val"
    return f"hm3d/{split}/{folder}/{m['code']}.basis.glb"


def _scene_id(f: Fields, item: dict, path: str) -> str:
    if item.get("scene_id") is not None:
        return f.string(item, "scene_id", path)
    history = f.string(item, "episode_history", path)
    if HM3D_FOLDER.match(history):
        return hm3d_scene_id(history)
    return history


def _optional_string(f: Fields, item: dict, key: str, path: str) -> str | None:
    value = item.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise f.error(f"{path}.{key}", f"expected a string, got {type(value).__name__}")
    return str(value)


def has_start_pose(item: Any) -> bool:
    """Whether a question item carries a start pose (3D-Mem's file does, OpenEQA's does not)."""
    return isinstance(item, dict) and "position" in item and "rotation" in item


def question_source(item: dict) -> str:
    """Where a question's scene comes from: ``hm3d``, ``scannet``, ``embedded`` or the id's prefix.

    OpenEQA names it in ``episode_history`` (``"hm3d-v0/…"``, ``"scannet-v0/…"``); 3D-Mem's file
    uses the HM3D folder name; embedded items carry an ``"embedded/…"`` ``scene_id``.
    """
    ident = str(item.get("scene_id") or item.get("episode_history") or "")
    if HM3D_FOLDER.match(ident) or ident.startswith(("hm3d", "data/scene_datasets/hm3d")):
        return "hm3d"
    head = ident.split("/")[0]
    return head.removesuffix("-v0") if head else "unknown"


def check_question(f0: Fields, item: Any, index: int) -> tuple[Fields, dict]:
    """The checks every question item passes, pose or not: ``question_id``, ``question``,
    ``answer``, ``category``, ``extra_answers``. Returns the episode-scoped fields and the item."""
    path = f"[{index}]"
    item = f0.dict_(item, path)
    f = f0.for_episode(item.get("question_id", index))
    f.ident(item, "question_id", path)
    if not f.string(item, "question", path).strip():
        raise f.error(f"{path}.question", "empty question")
    f.string(item, "answer", path)
    f.string(item, "category", path)
    extra = item.get("extra_answers") or []
    if not isinstance(extra, list) or not all(isinstance(a, str) for a in extra):
        raise f.error(f"{path}.extra_answers", "expected a list of strings")
    return f, item


def _parse_item(f0: Fields, item: Any, index: int, source: str) -> Episode:
    path = f"[{index}]"
    f, item = check_question(f0, item, index)
    question_id = f.ident(item, "question_id", path)
    question = f.string(item, "question", path)
    answer = f.string(item, "answer", path)
    extra = item.get("extra_answers") or []
    if "position" not in item or "rotation" not in item:
        missing = "position" if "position" not in item else "rotation"
        raise f.error(
            f"{path}.{missing}",
            "missing start pose; OpenEQA's file has none — use 3D-Mem's aeqa_questions-184.json "
            "(pass it as poses= to load_aeqa, or --poses to metanav dataset-info)",
        )
    start = f.pose_wxyz(item["position"], item["rotation"], f"{path}.position", f"{path}.rotation")
    ref = item.get("reference_path_length")
    reference = None if ref is None else f.number(ref, f"{path}.reference_path_length")
    if reference is not None and reference < 0:
        raise f.error(f"{path}.reference_path_length", f"must be >= 0, got {reference}")
    target_class = _optional_string(f, item, "class", path)
    subtask = Subtask(
        GoalType.QUESTION,
        category=target_class or "",
        goals=[],
        question=question,
        answer=answer,
        extra_answers=list(extra),
        question_category=f.string(item, "category", path),
        target_object_id=_optional_string(f, item, "object_id", path),
    )
    info = {"source": source, "index_in_file": index, "episode_history": item.get("episode_history")}
    return Episode(question_id, _scene_id(f, item, path), BENCHMARK, start, [subtask], reference, info)


def parse_aeqa(items: list[dict], source: str) -> list[Episode]:
    """Parse A-EQA question items (3D-Mem's shape: with ``position`` and ``rotation`` (w,x,y,z))."""
    f = Fields(str(source))
    items = f.list_(items, "<root>")
    episodes = [_parse_item(f, item, i, str(source)) for i, item in enumerate(items)]
    seen: set[str] = set()
    for ep in episodes:
        if ep.episode_id in seen:
            raise DatasetFormatError(str(source), "duplicate question_id", episode=ep.episode_id, field="question_id")
        seen.add(ep.episode_id)
    return episodes


def _read_list(path: Path, what: str) -> list:
    data = read_json(path)
    if not isinstance(data, list):
        raise DatasetFormatError(str(path), f"expected a JSON list of {what}")
    return data


def _read_ids(path: Path) -> list[str]:
    ids = _read_list(path, "question ids")
    for i, q in enumerate(ids):
        if not isinstance(q, str):
            raise DatasetFormatError(str(path), f"expected a question id string, got {type(q).__name__}", field=f"[{i}]")
    return ids


def _merge_poses(questions: list[dict], pose_items: list[dict], pose_source: str) -> list[dict]:
    """OpenEQA items + 3D-Mem's start poses (and HM3D folder names), matched by ``question_id``."""
    by_id = {}
    for i, item in enumerate(pose_items):
        if not isinstance(item, dict) or "question_id" not in item:
            raise DatasetFormatError(pose_source, "expected an object with question_id", field=f"[{i}]")
        by_id[str(item["question_id"])] = item
    merged = []
    for item in questions:
        extra = by_id.get(str(item.get("question_id")))
        if extra is None:
            merged.append(item)  # reported as a missing start pose by the parser, naming the question
            continue
        out = dict(item)
        for key in ("position", "rotation", "object_id", "class", "reference_path_length", "scene_id"):
            if key in extra:
                out[key] = extra[key]
        if isinstance(extra.get("episode_history"), str) and HM3D_FOLDER.match(extra["episode_history"]):
            out["episode_history"] = extra["episode_history"]
        merged.append(out)
    return merged


def _find_in_folder(folder: Path) -> tuple[Path, Path | None, Path | None]:
    """(questions, subset ids, poses) files of a folder holding either source."""
    candidates = [folder / AEQA_3DMEM_FILE, folder / "aeqa" / AEQA_3DMEM_FILE]
    for c in candidates:
        if c.is_file():
            return c, None, None
    for base in (folder, folder / "openeqa"):
        if (base / OPENEQA_FILE).is_file():
            subset = base / OPENEQA_SUBSET_FILE
            return base / OPENEQA_FILE, subset if subset.is_file() else None, None
    for base in (folder, folder / "aeqa"):
        named = sorted(base.glob("aeqa_questions*.json*")) if base.is_dir() else []
        named = [p for p in named if is_json_file(p)]
        if len(named) == 1:  # e.g. the embedded benchmark's aeqa_questions.json.gz
            return named[0], None, None
    raise FileNotFoundError(
        f"no A-EQA questions in {folder}: expected {AEQA_3DMEM_FILE} (3D-Mem) or {OPENEQA_FILE} "
        f"(+ {OPENEQA_SUBSET_FILE}) from OpenEQA"
    )


def resolve_files(
    path: str | os.PathLike[str], subset: str | os.PathLike[str] | Iterable[str] | None = None
) -> tuple[Path, str | os.PathLike[str] | Iterable[str] | None]:
    """The questions file a path names (a folder holding either source, or the file itself) and the
    subset to apply: the one given, else OpenEQA's 184-id list when it lies beside its file."""
    p = Path(path)
    auto_subset: Path | None = None
    if p.is_dir():
        p, auto_subset, _ = _find_in_folder(p)
    elif p.is_file() and not is_json_file(p):
        raise DatasetFormatError(str(p), f"not an A-EQA questions file: expected a .json file such as "
                                 f"aeqa_questions-184.json (3D-Mem) or {OPENEQA_FILE} (OpenEQA)")
    elif not is_json_file(p):
        raise FileNotFoundError(f"A-EQA file not found: {p}")
    if subset is None and auto_subset is None and p.name == OPENEQA_FILE and (p.parent / OPENEQA_SUBSET_FILE).is_file():
        auto_subset = p.parent / OPENEQA_SUBSET_FILE
    return p, subset if subset is not None else auto_subset


def read_questions(path: Path) -> list:
    """The file's JSON list of question items (``DatasetFormatError`` if it is not one)."""
    return _read_list(Path(path), "questions")


def select_subset(items: list, subset: str | os.PathLike[str] | Iterable[str], source: Path) -> list:
    """The items of the subset's question ids, in the subset's order; an id not in the file is an error."""
    ids = _read_ids(Path(subset)) if isinstance(subset, (str, os.PathLike)) else [str(q) for q in subset]
    by_id = {str(item.get("question_id")): item for item in items if isinstance(item, dict)}
    missing = [q for q in ids if q not in by_id]
    if missing:
        raise DatasetFormatError(str(source), f"{len(missing)} subset question ids not in the file, e.g. {missing[0]}",
                                 episode=missing[0], field="question_id")
    return [by_id[q] for q in ids]


def load_aeqa(
    path: str | os.PathLike[str],
    subset: str | os.PathLike[str] | Iterable[str] | None = None,
    poses: str | os.PathLike[str] | None = None,
    path_lengths: Mapping[str, float] | None = None,
) -> list[Episode]:
    """Load A-EQA episodes.

    ``path``: 3D-Mem's ``aeqa_questions-184.json``, OpenEQA's ``open-eqa-v0.json``, or a folder holding
    one of them. ``subset``: the 184-id list (a file or ids); for OpenEQA's file it defaults to the
    ``open-eqa-v0-184-questions.json`` beside it. ``poses``: a 3D-Mem file supplying start poses for
    OpenEQA's questions (which have none). ``path_lengths``: question id → human path length (m) for
    LLM-SPL, overriding the items' ``reference_path_length``. Order: the subset's order when one is
    given, else the file's.
    """
    p, subset = resolve_files(path, subset)
    items = read_questions(p)
    if subset is not None:
        items = select_subset(items, subset, p)
    if poses is not None:
        items = _merge_poses(items, _read_list(Path(poses), "questions with poses"), str(poses))
    episodes = parse_aeqa(items, str(p))
    if path_lengths is not None:
        for ep in episodes:
            if ep.episode_id in path_lengths:
                ep.reference_path_length = float(path_lengths[ep.episode_id])
    return episodes
