"""The object and room vocabulary of the embedded houses, loaded once from ``sim/data/vocabulary.json``.

Keeping the vocabulary in a data file (not code) lets the episode generator, the renderer and the
ground-truth semantic table read one source: category names in HM3D/GOAT style, their synonyms (for
the OVON synonyms split), the room priors that place them, and the primitive recipe that gives each
category its own shape.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any

PLACEMENTS = ("wall", "free", "mounted", "surface")
SHAPES = ("box", "cyl", "zcyl", "sph", "cone")
ROLES = ("p", "s", "a", "d", "g")


@dataclass(frozen=True)
class Part:
    """One primitive of a recipe, in fractions of the object's bounding box (origin bottom centre)."""

    shape: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    role: str


@dataclass(frozen=True)
class CategorySpec:
    name: str
    synonyms: tuple[str, ...]
    recipe: str
    size: tuple[float, float, float]  # nominal width (x), height (y), depth (z) in metres
    placement: str
    colors: tuple[str, ...]
    materials: tuple[str, ...]
    rooms: dict[str, tuple[float, int, int]]  # room type -> (probability, min count, max count)
    companions: tuple[tuple[str, str, float], ...] = ()
    supports: tuple[str, ...] = ()
    mount_height: tuple[float, float] = (1.2, 1.6)
    walkable: bool = False  # rugs: rendered, but no obstacle for navigation


@dataclass(frozen=True)
class RoomSpec:
    name: str
    floor_rgb: tuple[int, int, int]
    wall_rgb: tuple[int, int, int]
    size_range: tuple[float, float]


@dataclass(frozen=True)
class Vocabulary:
    categories: dict[str, CategorySpec]
    recipes: dict[str, tuple[Part, ...]]
    colors: dict[str, tuple[int, int, int]]
    materials: tuple[str, ...]
    rooms: dict[str, RoomSpec]
    synonym_to_category: dict[str, str] = field(default_factory=dict)

    def category(self, name: str) -> CategorySpec:
        if name not in self.categories:
            raise KeyError(f"unknown object category {name!r}")
        return self.categories[name]

    def canonical(self, name: str) -> str | None:
        """Category for a name or synonym (case-insensitive), None if unknown."""
        return self.synonym_to_category.get(name.strip().lower())


def _part(raw: list[Any], recipe: str) -> Part:
    if len(raw) != 8 or raw[0] not in SHAPES or raw[7] not in ROLES:
        raise ValueError(f"recipe {recipe!r}: malformed part {raw}")
    return Part(raw[0], tuple(map(float, raw[1:4])), tuple(map(float, raw[4:7])), raw[7])  # type: ignore[arg-type]


def _category(raw: dict[str, Any]) -> CategorySpec:
    if raw["placement"] not in PLACEMENTS:
        raise ValueError(f"category {raw['name']!r}: unknown placement {raw['placement']!r}")
    return CategorySpec(
        name=raw["name"],
        synonyms=tuple(raw.get("synonyms", ())),
        recipe=raw["recipe"],
        size=tuple(map(float, raw["size"])),  # type: ignore[arg-type]
        placement=raw["placement"],
        colors=tuple(raw["colors"]),
        materials=tuple(raw["materials"]),
        rooms={k: (float(v[0]), int(v[1]), int(v[2])) for k, v in raw.get("rooms", {}).items()},
        companions=tuple((c[0], c[1], float(c[2])) for c in raw.get("companions", ())),
        supports=tuple(raw.get("supports", ())),
        mount_height=tuple(map(float, raw.get("mount_height", (1.2, 1.6)))),  # type: ignore[arg-type]
        walkable=bool(raw.get("walkable", False)),
    )


def _check(vocab: Vocabulary) -> None:
    """Cross-references must resolve, so a typo in the data file fails at import, not mid-episode."""
    names = set(vocab.categories)
    for spec in vocab.categories.values():
        problems = [f"recipe {spec.recipe}" for _ in [0] if spec.recipe not in vocab.recipes]
        problems += [f"support {s}" for s in spec.supports if s not in names]
        problems += [f"companion {c[0]}" for c in spec.companions if c[0] not in names]
        problems += [f"room {r}" for r in spec.rooms if r not in vocab.rooms]
        problems += [f"colour {c}" for c in spec.colors if c not in vocab.colors]
        problems += [f"material {m}" for m in spec.materials if m not in vocab.materials]
        if problems:
            raise ValueError(f"vocabulary category {spec.name!r} refers to unknown {', '.join(problems)}")


@lru_cache(maxsize=1)
def load_vocabulary() -> Vocabulary:
    text = (resources.files("metanav.sim") / "data" / "vocabulary.json").read_text(encoding="utf-8")
    raw = json.loads(text)
    cats = {c["name"]: _category(c) for c in raw["categories"]}
    recipes = {k: tuple(_part(p, k) for p in v) for k, v in raw["recipes"].items()}
    rooms = {
        k: RoomSpec(k, tuple(v["floor"]), tuple(v["wall"]), tuple(v["size"]))  # type: ignore[arg-type]
        for k, v in raw["rooms"].items()
    }
    syn: dict[str, str] = {}
    for spec in cats.values():
        for s in (spec.name, *spec.synonyms):
            syn.setdefault(s.lower(), spec.name)
    vocab = Vocabulary(
        cats, recipes, {k: tuple(v) for k, v in raw["colors"].items()}, tuple(raw["materials"]), rooms, syn
    )
    _check(vocab)
    return vocab


def category_names() -> list[str]:
    """Every object category the embedded generator can place, sorted: the embedded benchmark's fixed
    vocabulary (the same for every house, like a real benchmark's category set)."""
    return sorted(load_vocabulary().categories)
