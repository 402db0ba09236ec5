"""Where an episode's HM3D scene lives on disk (pure path logic: no habitat-sim needed).

Benchmark files name scenes relative to habitat's ``data/scene_datasets`` folder:
GOAT-Bench ``"hm3d/val//00843-DYehNKdT76V/DYehNKdT76V.basis.glb"`` (sic, double slash), HM3D-OVON
``"hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"``, and our A-EQA loader builds the same shape
from 3D-Mem's folder names. Users point ``habitat.scenes_dir`` at either ``data/scene_datasets`` (which
holds ``hm3d/``) or the ``hm3d`` folder itself (which holds ``train/`` and ``val/``); both work.

Beside each ``X.basis.glb`` HM3D ships ``X.basis.navmesh`` (the navigation mesh) and, for the annotated
scenes, ``X.semantic.glb`` + ``X.semantic.txt`` (instance ids and categories). A scene dataset
config (``hm3d_annotated_basis.scene_dataset_config.json`` at the top of ``hm3d/``, or the
downloader's per-split ``hm3d/val/hm3d_annotated_val_basis.scene_dataset_config.json``) ties them
together; without one habitat-sim loads the mesh but no semantics. The nearest one above the scene
is used unless ``habitat.scene_dataset_config`` names one.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

DEFAULT_SCENE_PATH_PREFIX = "data/scene_datasets/"  # habitat-lab strips this from scene ids too
# Scene dataset configs, most useful first: the annotated ones make habitat-sim load semantics. The
# downloader names them per split too (``hm3d/val/hm3d_annotated_val_basis.scene_dataset_config.json``).
DATASET_CONFIG_PATTERNS = (
    "hm3d_annotated_basis.scene_dataset_config.json",
    "hm3d_annotated_*basis.scene_dataset_config.json",
    "hm3d_basis.scene_dataset_config.json",
    "hm3d_*basis.scene_dataset_config.json",
)


@dataclass(frozen=True)
class ScenePaths:
    """The files habitat-sim needs for one scene (``semantic_*`` / ``dataset_config`` may be absent)."""

    scene_id: str
    glb: Path
    navmesh: Path | None
    semantic_glb: Path | None
    semantic_txt: Path | None
    dataset_config: Path | None

    @property
    def has_semantics(self) -> bool:
        return self.semantic_glb is not None and self.semantic_txt is not None and self.dataset_config is not None


def normalize_scene_id(scene_id: str) -> str:
    """``"./data/scene_datasets/hm3d/val//X/X.basis.glb"`` → ``"hm3d/val/X/X.basis.glb"``."""
    s = scene_id.replace("\\", "/")
    while "//" in s:
        s = s.replace("//", "/")
    s = s.removeprefix("./")
    s = s.removeprefix(DEFAULT_SCENE_PATH_PREFIX)
    return s


def scene_candidates(scene_id: str, scenes_dir: str | os.PathLike[str]) -> list[Path]:
    """Paths where the scene's ``.basis.glb`` may be, most likely first."""
    rel = normalize_scene_id(scene_id)
    if os.path.isabs(rel):
        return [Path(rel)]
    root = Path(scenes_dir)
    out = [root / rel]
    if rel.startswith("hm3d/"):
        out.append(root / rel[len("hm3d/"):])  # scenes_dir is the hm3d folder itself
    parts = rel.split("/")
    if len(parts) >= 2:
        out.append(root / "/".join(parts[-2:]))  # a flat folder of scene folders
    seen: list[Path] = []
    for p in out:
        if p not in seen:
            seen.append(p)
    return seen


def _sibling(glb: Path, suffix: str) -> Path | None:
    name = glb.name
    stem = name[: -len(".basis.glb")] if name.endswith(".basis.glb") else glb.stem
    p = glb.with_name(stem + suffix)
    return p if p.is_file() else None


def _dataset_config(glb: Path, root: Path) -> Path | None:
    """The scene dataset config in the nearest ancestor of the scene (up to ``root``'s parent)."""
    stop = root.resolve().parent
    folder = glb.resolve().parent
    while True:
        for pattern in DATASET_CONFIG_PATTERNS:
            found = sorted(p for p in folder.glob(pattern) if p.is_file())
            if found:
                return found[0]
        if folder == stop or folder.parent == folder:
            return None
        folder = folder.parent


def resolve_scene(
    scene_id: str, scenes_dir: str | os.PathLike[str], dataset_config: str | os.PathLike[str] | None = None
) -> ScenePaths:
    """Find a scene's files; ``FileNotFoundError`` lists every place that was looked at."""
    if not str(scenes_dir):
        raise FileNotFoundError(
            f"no HM3D scenes folder configured for scene {scene_id!r}: set habitat.scenes_dir=<path to "
            "data/scene_datasets or to the hm3d folder>"
        )
    candidates = scene_candidates(scene_id, scenes_dir)
    glb = next((p for p in candidates if p.is_file()), None)
    if glb is None:
        looked = ", ".join(str(p) for p in candidates)
        raise FileNotFoundError(f"HM3D scene {scene_id!r} not found; looked for: {looked}")
    config = Path(dataset_config) if dataset_config else _dataset_config(glb, Path(scenes_dir))
    if config is not None and not config.is_file():
        raise FileNotFoundError(f"scene dataset config not found: {config}")
    return ScenePaths(
        scene_id=scene_id,
        glb=glb,
        navmesh=_sibling(glb, ".basis.navmesh"),
        semantic_glb=_sibling(glb, ".semantic.glb"),
        semantic_txt=_sibling(glb, ".semantic.txt"),
        dataset_config=config,
    )
