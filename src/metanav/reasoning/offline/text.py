"""Text about map objects, read the same way by the offline scorer and the offline answerer.

Both turn a map object into words and look for words in a goal or a question: the word splitter and
the phrase finder, the colour a description names (or the name of the mean colour), the shaded RGB
distance both rank colour words by, the objects standing next to one another, and the content words
of a question. Both import them from here rather than from each other, so
:mod:`metanav.reasoning.offline.backend` (which builds the answerer) and
:mod:`metanav.reasoning.offline.answer` do not import one another.
"""

from __future__ import annotations

import re

import numpy as np

from metanav.reasoning.base import color_name
from metanav.types import MapObject

NEIGHBOUR_RADIUS_M = 2.0  # objects this close to an object are its "neighbours" in descriptions
COLOR_WORDS = frozenset(
    ("white", "black", "grey", "gray", "brown", "beige", "red", "blue", "green", "yellow", "orange", "pink", "purple",
     "teal", "cream", "silver", "navy", "olive", "gold", "dark", "light")
)
_STOP = frozenset(
    ("a", "an", "the", "of", "to", "in", "on", "at", "is", "are", "was", "were", "be", "this", "that", "there", "it",
     "its", "with", "and", "or", "for", "by", "from", "what", "which")
)


def _words(text: str) -> list[str]:
    return re.findall(r"[a-z0-9]+", text.lower())


def _mentions(text: str, phrase: str) -> int:
    """Index of the first mention of ``phrase`` (singular or plural) in ``text``, -1 if none."""
    words = _words(text)
    target = _words(phrase)
    if not target:
        return -1
    n = len(target)
    for i in range(len(words) - n + 1):
        window = words[i : i + n]
        last = window[-1]
        if window[:-1] == target[:-1] and last in (target[-1], target[-1] + "s", target[-1] + "es"):
            return i
    return -1


COLOR_PHRASES = ("dark brown", "light blue", "dark blue", "light green", "dark green", "light grey", "dark grey")


def _shaded_distance(observed: np.ndarray, reference: np.ndarray) -> float:
    """RGB distance after the best brightness factor in [0.45, 1.25]: a mapped mean colour is the
    object's colour times the shading, so a beige table in shadow is still beige, not grey."""
    scale = float(np.clip(observed @ reference / max(float(reference @ reference), 1e-9), 0.45, 1.25))
    return float(np.sum((observed - scale * reference) ** 2))


def object_color(obj: MapObject) -> str:
    """The colour the description names (two-word colours first), else the name of the mean colour."""
    text = obj.description.lower()
    found = [(pos, -len(c), c) for c in COLOR_PHRASES if (pos := _mentions(text, c)) >= 0]
    found += [(i, -len(w), w) for i, w in enumerate(_words(text)) if w in COLOR_WORDS and w not in ("dark", "light")]
    if found:
        return min(found)[2]
    return color_name(obj.mean_color) if tuple(obj.mean_color) != (0, 0, 0) else ""


def neighbours(obj: MapObject, objects: list[MapObject], radius_m: float = NEIGHBOUR_RADIUS_M) -> list[MapObject]:
    out = []
    for o in objects:
        if o.object_id != obj.object_id:
            d = float(np.linalg.norm((o.centroid - obj.centroid)[[0, 2]]))
            if d <= radius_m:
                out.append((d, o))
    out.sort(key=lambda t: (t[0], t[1].object_id))
    return [o for _, o in out]


QUESTION_WORDS = frozenset(
    ("how", "many", "much", "color", "colour", "material", "made", "which", "where", "who", "why", "when",
     "anywhere", "house", "home", "does", "do", "can", "has", "have", "top", "kind", "type")
)


def question_focus(question: str) -> str:
    """The content words of a question ("How many pictures are there in the kitchen?" → "pictures
    kitchen"): what exploration should look for, without the question's template words, whose
    similarity to every object would blur the scores."""
    words = [w for w in _words(question) if w not in _STOP and w not in QUESTION_WORDS]
    return " ".join(words) or question
