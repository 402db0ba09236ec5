"""Object states the embedded simulator renders: open / closed, on / off, full / empty.

A-EQA asks "is the lamp on?", "is the cabinet open?", "is the basket full?" (object state
recognition, 27 of its 184 questions), so some categories carry a state that a camera can see:

* **open / closed** (cabinet, wardrobe, refrigerator): an open one shows its dark interior where the
  door was (the body's front face and the parts mounted on the door take :data:`INTERIOR_RGB`);
* **on / off** (lamp, floor lamp, tv, computer monitor): a lamp that is on has a glowing shade
  (:data:`GLOW_RGB`, saturated warm yellow), one that is off a dim shade (its colour × 0.45); a
  screen that is on is bright blue (:data:`SCREEN_ON_RGB`), one that is off near black;
* **full / empty** (bowl, laundry basket, basket): a full one shows its contents on top (fruit or
  clothes: several saturated colours, one per triangle), an empty one its shadowed inside.

States only recolour triangles an object already has, never add or move geometry, so view points,
image goals, instance ids and the GOAT / OVON files of a seed are exactly what they were without
states. A state is drawn from its own generator seeded by (house seed, instance id), so it never
consumes the house generator's random stream and every state of a pair is equally likely.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

INTERIOR_RGB = (14, 12, 10)
GLOW_RGB = (255, 214, 92)
SCREEN_ON_RGB = (96, 160, 250)
SCREEN_OFF_RGB = (16, 16, 20)
FRUIT_RGB = ((214, 40, 30), (240, 140, 20), (90, 170, 40))
CLOTHES_RGB = ((60, 90, 200), (200, 50, 80), (240, 200, 60), (40, 160, 150))
OFF_SHADE_FACTOR = 0.45  # an unlit lamp shade: its colour this much darker
EMPTY_INSIDE_FACTOR = 0.5  # the inside of an empty bowl or basket: its colour in shadow
BOX_FRONT_TRIANGLES = (10, 11)  # the +z face of metanav.sim.meshes.unit_primitive("box")
CAP_TRIANGLES = 16  # the top cap of a "cyl" / "cone" primitive: its last 16 triangles
_STATE_SEED = 0x57A7E


@dataclass(frozen=True)
class StateSpec:
    """What state a category can be in and which of its recipe parts shows it."""

    states: tuple[str, str]  # (the state asked about first, its opposite): ("open", "closed")
    effect: str  # "door", "shade", "screen", "contents"
    part: int  # index of the recipe part that shows the state


STATEFUL: dict[str, StateSpec] = {
    "cabinet": StateSpec(("open", "closed"), "door", 0),
    "wardrobe": StateSpec(("open", "closed"), "door", 0),
    "refrigerator": StateSpec(("open", "closed"), "door", 0),
    "lamp": StateSpec(("on", "off"), "shade", 2),
    "floor lamp": StateSpec(("on", "off"), "shade", 2),
    "tv": StateSpec(("on", "off"), "screen", 1),
    "computer monitor": StateSpec(("on", "off"), "screen", 1),
    "bowl": StateSpec(("full", "empty"), "contents", 1),
    "laundry basket": StateSpec(("full", "empty"), "contents", 1),
    "basket": StateSpec(("full", "empty"), "contents", 1),
}
# Which contents a full container shows.
CONTENTS = {"bowl": FRUIT_RGB, "laundry basket": CLOTHES_RGB, "basket": CLOTHES_RGB}


def object_state(house_seed: int, instance_id: int, category: str) -> str | None:
    """The state of an instance (None for a category without states); deterministic, 50 / 50."""
    spec = STATEFUL.get(category)
    if spec is None:
        return None
    rng = np.random.default_rng([int(house_seed), int(instance_id), _STATE_SEED])
    return spec.states[int(rng.integers(2))]


def _per_triangle(rgb: np.ndarray, n: int) -> np.ndarray:
    rgb = np.asarray(rgb, dtype=np.float64)
    return rgb.copy() if rgb.ndim == 2 else np.tile(rgb, (n, 1))


def apply_state(
    category: str, state: str | None, part_centers: list[tuple[float, float, float]],
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Recolour an object's parts ``(vertices, faces, rgb)`` (from ``meshes.object_mesh``) for its
    state; ``part_centers`` are the recipe parts' centres (fractions of the bounding box), which tell
    the parts mounted on a door (centre z ≥ 0.5) apart. Geometry is returned unchanged."""
    spec = STATEFUL.get(category)
    if spec is None or state is None or spec.part >= len(parts):
        return parts
    on = state == spec.states[0]
    out = list(parts)
    v, f, rgb = out[spec.part]
    n = len(f)
    if spec.effect == "door":
        if on:
            colors = _per_triangle(rgb, n)
            colors[list(BOX_FRONT_TRIANGLES)] = INTERIOR_RGB
            out[spec.part] = (v, f, colors)
            for k, center in enumerate(part_centers):
                if k != spec.part and center[2] >= 0.5 and k < len(out):
                    pv, pf, _ = out[k]
                    out[k] = (pv, pf, np.array(INTERIOR_RGB, dtype=np.float64))
    elif spec.effect == "shade":
        out[spec.part] = (v, f, np.array(GLOW_RGB, dtype=np.float64) if on else np.asarray(rgb) * OFF_SHADE_FACTOR)
    elif spec.effect == "screen":
        out[spec.part] = (v, f, np.array(SCREEN_ON_RGB if on else SCREEN_OFF_RGB, dtype=np.float64))
    elif spec.effect == "contents":
        colors = _per_triangle(rgb, n)
        cap = np.arange(n - CAP_TRIANGLES, n)
        if on:
            palette = np.array(CONTENTS.get(category, FRUIT_RGB), dtype=np.float64)
            colors[cap] = palette[np.arange(len(cap)) % len(palette)]
        else:
            colors[cap] = colors[cap] * EMPTY_INSIDE_FACTOR
        out[spec.part] = (v, f, colors)
    return out
