"""Helpers shared by the benchmark loaders: reading ``.json`` / ``.json.gz`` and checked field access.

Every accessor takes the field's path (``"goals['X.basis.glb_bed'][0].view_points[2]"``) and raises
:class:`~metanav.benchmarks.errors.DatasetFormatError` naming the file, the episode and that path, so
one broken entry in a large download is found at once. Unknown extra fields are never looked at.
"""

from __future__ import annotations

import gzip
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from metanav.benchmarks.errors import DatasetFormatError
from metanav.types import Pose

JSON_SUFFIXES = (".json.gz", ".json")


def is_json_file(path: Path) -> bool:
    return path.is_file() and path.name.endswith(JSON_SUFFIXES)


def read_json(path: str | os.PathLike[str]) -> Any:
    """Load a ``.json`` or ``.json.gz`` file (gzip is detected by its magic bytes, not the name)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"benchmark file not found: {p}")
    with open(p, "rb") as fh:
        magic = fh.read(2)
    try:
        if magic == b"\x1f\x8b":
            with gzip.open(p, "rt", encoding="utf-8") as fh:
                return json.load(fh)
        with open(p, encoding="utf-8") as fh:
            return json.load(fh)
    except (json.JSONDecodeError, UnicodeDecodeError, EOFError, gzip.BadGzipFile) as exc:
        raise DatasetFormatError(str(p), f"not valid JSON ({exc})") from exc


def scene_basename(scene_id: str) -> str:
    """Last path component of a scene id, extension kept — the prefix of the files' goal keys.

    GOAT-Bench (``scene_id.split("/")[-1]``) and HM3D-OVON (``os.path.basename``) both keep
    ``.basis.glb``: ``"hm3d/val//00843-DYehNKdT76V/DYehNKdT76V.basis.glb"`` → ``"DYehNKdT76V.basis.glb"``.
    Embedded houses (``"embedded/seed-00042"``) give ``"seed-00042"``.
    """
    return scene_id.replace("\\", "/").rstrip("/").split("/")[-1]


def scene_stem(scene_id: str) -> str:
    """Scene basename without extensions (``"DYehNKdT76V"``): a fallback goal-key prefix."""
    return scene_basename(scene_id).split(".")[0]


def goal_key(scene_id: str, category: str) -> str:
    """The goal key the real files use: ``f"{basename(scene_id)}_{category}"``."""
    return f"{scene_basename(scene_id)}_{category}"


@dataclass(frozen=True)
class Fields:
    """Checked access to one file's (and optionally one episode's) fields."""

    source: str
    episode: str | None = None

    def for_episode(self, episode: Any) -> Fields:
        return Fields(self.source, None if episode is None else str(episode))

    def error(self, field: str, problem: str) -> DatasetFormatError:
        return DatasetFormatError(self.source, problem, episode=self.episode, field=field)

    def require(self, obj: Any, key: str, path: str) -> Any:
        if not isinstance(obj, dict):
            raise self.error(path, f"expected an object, got {type(obj).__name__}")
        if key not in obj:
            raise self.error(f"{path}.{key}" if path else key, "missing")
        return obj[key]

    def string(self, obj: dict, key: str, path: str, allow_none: bool = False) -> str | None:
        value = self.require(obj, key, path)
        if value is None and allow_none:
            return None
        if not isinstance(value, str):
            raise self.error(_join(path, key), f"expected a string, got {_kind(value)}")
        return value

    def ident(self, obj: dict, key: str, path: str) -> str:
        """An identifier that some files store as int and others as str (episode ids)."""
        value = self.require(obj, key, path)
        if isinstance(value, bool) or not isinstance(value, (str, int)):
            raise self.error(_join(path, key), f"expected a string or integer id, got {_kind(value)}")
        return str(value)

    def dict_(self, value: Any, path: str) -> dict:
        if not isinstance(value, dict):
            raise self.error(path, f"expected an object, got {_kind(value)}")
        return value

    def list_(self, value: Any, path: str) -> list:
        if not isinstance(value, list):
            raise self.error(path, f"expected a list, got {_kind(value)}")
        return value

    def number(self, value: Any, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(path, f"expected a finite number, got {_kind(value)}")
        return float(value)

    def integer(self, value: Any, path: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(path, f"expected an integer, got {_kind(value)}")
        return int(value)

    def vector(self, value: Any, path: str, n: int) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise self.error(path, f"expected a list of {n} numbers, got {_kind(value)}")
        return np.array([self.number(v, f"{path}[{i}]") for i, v in enumerate(value)], dtype=np.float64)

    def pose_xyzw(self, position: Any, rotation: Any, path_pos: str, path_rot: str) -> Pose:
        """Pose from a Habitat-style (x, y, z, w) quaternion (GOAT-Bench, HM3D-OVON)."""
        pos = self.vector(position, path_pos, 3)
        rot = self.vector(rotation, path_rot, 4)
        if np.linalg.norm(rot) < 1e-9:
            raise self.error(path_rot, "quaternion is zero")
        return Pose.from_xyzw(pos, rot)

    def pose_wxyz(self, position: Any, rotation: Any, path_pos: str, path_rot: str) -> Pose:
        """Pose from a (w, x, y, z) quaternion (3D-Mem's A-EQA file)."""
        pos = self.vector(position, path_pos, 3)
        rot = self.vector(rotation, path_rot, 4)
        if np.linalg.norm(rot) < 1e-9:
            raise self.error(path_rot, "quaternion is zero")
        return Pose.from_wxyz(pos, rot)


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Reorder a Habitat (x, y, z, w) quaternion into the project's (w, x, y, z), normalised."""
    x, y, z, w = np.asarray(q, dtype=np.float64).reshape(4)
    out = np.array([w, x, y, z])
    return out / np.linalg.norm(out)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)  # inf / nan: say which
    return type(value).__name__


def json_files_in(folder: Path) -> list[Path]:
    """The ``.json`` / ``.json.gz`` files of a folder, sorted by name (deterministic order)."""
    return sorted((p for p in folder.iterdir() if is_json_file(p)), key=lambda p: p.name)
