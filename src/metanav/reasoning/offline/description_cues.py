"""What a mapped instance's own appearance says about a description: its colour and its size.

Both read only what the semantic map holds for an object — its mean RGB colour and its box — and
the words the description gives the head
(:class:`~metanav.reasoning.offline.description_goal.DescriptionGoal`).

* **Colour** is compared in CIELAB (``skimage.color``), where distances follow what people see,
  after the best brightness factor in [0.45, 1.25]: a mapped mean colour is the object's colour times
  its shading, so a beige table in shadow is still beige. The result is graded — how many CIEDE2000
  units the named colour lies behind the colour name that fits the object best (0: the named colour
  is the best name) — so candidates can be ranked, not only passed or failed.
* **Size** words ("small", "large", "tall" …) are relative: a "small radiator" is one smaller than the
  other radiators, so a size word is checked against the other mapped instances of the same category
  and says nothing while only one is mapped.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from skimage.color import deltaE_ciede2000, rgb2lab

from metanav.types import MapObject

# Reference colours of the colour words (sRGB, 0-255), as household objects are painted; the
# offline backend's image-goal colour rule reads the same table.
COLOR_RGB: dict[str, tuple[int, int, int]] = {
    "black": (20, 20, 20), "white": (235, 235, 235), "grey": (128, 128, 128), "gray": (128, 128, 128),
    "red": (200, 30, 30), "orange": (230, 130, 30), "yellow": (230, 210, 40), "green": (40, 150, 50),
    "blue": (40, 70, 200), "purple": (130, 50, 160), "pink": (230, 140, 170), "brown": (120, 75, 40),
    "beige": (210, 190, 150), "teal": (0, 128, 128), "cream": (240, 230, 200), "silver": (190, 190, 190),
    "navy": (30, 40, 110), "olive": (110, 110, 40), "gold": (200, 170, 50), "dark brown": (80, 50, 30),
    "light blue": (150, 190, 230), "dark blue": (20, 30, 120), "light green": (140, 210, 140),
    "dark green": (20, 80, 30), "light grey": (190, 190, 190), "dark grey": (70, 70, 70),
}
COLOR_ALIASES = {"gray": "grey", "golden": "gold", "light gray": "light grey", "dark gray": "dark grey",
                 "ivory": "cream", "tan": "beige", "maroon": "red", "turquoise": "teal", "cyan": "teal"}
SHADING_RANGE = (0.45, 1.25)  # brightness factors a rendered or photographed surface takes
# Size words that say "smaller than the others" / "larger than the others".
SMALLER_WORDS = frozenset(("small", "little", "tiny", "short", "low", "mini", "narrow"))
LARGER_WORDS = frozenset(("large", "big", "tall", "huge", "long", "wide", "high", "giant"))

_REF_NAMES = tuple(n for n in COLOR_RGB if n not in COLOR_ALIASES)  # "gray" is "grey"
_REF_RGB = np.array([COLOR_RGB[n] for n in _REF_NAMES], dtype=np.float64)


def color_word(word: str) -> str | None:
    """The reference name of a colour word ("gray" → "grey"); None for a word without a reference."""
    word = COLOR_ALIASES.get(word.strip().lower(), word.strip().lower())
    return word if word in COLOR_RGB else None


def color_distances(rgb: Sequence[int]) -> dict[str, float]:
    """CIEDE2000 distance (unitless, ~1 = just noticeable) from a mean RGB colour to each reference
    colour, each reference first scaled by the brightness factor in ``SHADING_RANGE`` that fits best."""
    obs = np.asarray(rgb, dtype=np.float64)
    scale = np.clip(_REF_RGB @ obs / np.maximum((_REF_RGB**2).sum(axis=1), 1e-9), *SHADING_RANGE)
    shaded = np.clip(_REF_RGB * scale[:, None], 0.0, 255.0)
    lab_ref = rgb2lab((shaded / 255.0)[None])[0]
    lab_obs = rgb2lab((obs / 255.0)[None, None])[0, 0]
    dist = deltaE_ciede2000(np.broadcast_to(lab_obs, lab_ref.shape), lab_ref)
    return dict(zip(_REF_NAMES, dist.tolist()))


def color_excess(obj: MapObject, wanted: Sequence[str]) -> float | None:
    """How far (CIEDE2000 units) the best-fitting of the ``wanted`` colour words lies behind the
    colour name nearest the object's mean colour: 0 when a wanted word is the nearest name. None
    when no wanted word has a reference colour or the map holds no colour for the object."""
    names = [n for n in (color_word(w) for w in wanted) if n is not None]
    if not names or tuple(obj.mean_color) == (0, 0, 0):
        return None
    dist = color_distances(obj.mean_color)
    best = min(dist.values())
    return float(min(dist[n] for n in names) - best)


def object_extent_m(obj: MapObject) -> float:
    """The largest side of the object's mapped box, metres."""
    return float(np.max(obj.size))


def size_agrees(obj: MapObject, size_word: str, others: Sequence[MapObject], margin: float) -> bool | None:
    """Whether ``obj`` is as the size word says, against the median extent of the ``others`` (the other
    mapped instances of its category): it agrees when smaller (larger) than that by the factor
    ``margin`` or more, contradicts when larger (smaller) by it; None when the word is no size
    comparison, nothing else is mapped, or the difference is within the margin."""
    word = size_word.strip().lower()
    sign = -1.0 if word in SMALLER_WORDS else (1.0 if word in LARGER_WORDS else 0.0)
    rest = [object_extent_m(o) for o in others if o.object_id != obj.object_id]
    if sign == 0.0 or not rest:
        return None
    ratio = object_extent_m(obj) / max(float(np.median(rest)), 1e-6)
    log_ratio = sign * float(np.log(ratio))
    if abs(log_ratio) < float(np.log(margin)):
        return None
    return log_ratio > 0
