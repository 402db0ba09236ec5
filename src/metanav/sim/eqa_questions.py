"""Embedded EQA questions in A-EQA's seven categories, each answerable only by looking in this house.

A-EQA (OpenEQA's 184 active questions) spreads its questions over seven categories; the generator
draws a category in the same shares (:data:`CATEGORY_SHARES`) and then one of its templates. Every
template is built so that the question's wording does not give its answer away:

* **answer first** — a template first picks the answer it will have (:class:`AnswerBalancer`: a
  round robin over the template's answer classes, offset per house) and then looks for objects that
  give that answer; so "Is there a X in the kitchen?" is "yes" as often as "no" in the *same*
  wording, counts are spread over 0, 1, 2 and 3 or more, and states are open as often as closed;
* **plausible negatives** — a "no" asks about something that could be there (a category the room
  priors put in that room type; a colour from the category's own palette, not a near-synonym of
  the true one; a room the category is found in elsewhere);
* **look, don't guess** — locations are asked half the time about objects outside their most
  typical room type, colours only for categories whose body shows their colour, states only for the
  categories :mod:`metanav.sim.states` renders.

A question names its object so that exactly one instance fits ("the cabinet in the office" when the
office is the house's only one and holds one cabinet, else "the white cabinet" when that is unique).
Each draft says which objects and rooms show its answer: they give the reference path (LLM-SPL)
and where the start must be far from.
"""

from __future__ import annotations

import zlib
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from metanav.sim.house import House, ObjectInstance, Room
from metanav.sim.states import STATEFUL, object_state

# A-EQA's category counts over its 184 questions (aeqa_questions-184.json).
CATEGORY_SHARES: dict[str, int] = {
    "object localization": 35,
    "attribute recognition": 33,
    "world knowledge": 28,
    "object state recognition": 27,
    "object recognition": 25,
    "spatial understanding": 19,
    "functional reasoning": 17,
}
NUMBER_WORDS = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten"]
# Everyday purposes and the categories that serve them: common knowledge (an LLM's, not the house's).
PURPOSES: dict[str, tuple[str, ...]] = {
    "play music": ("piano", "guitar"),
    "exercise": ("exercise bike",),
    "take a bath": ("bathtub",),
    "iron a shirt": ("ironing board",),
    "wash my clothes": ("washing machine",),
    "dry my clothes": ("dryer",),
    "make toast": ("toaster",),
    "boil water for tea": ("kettle",),
    "warm up by a fire": ("fireplace",),
    "print a document": ("printer",),
    "make an espresso": ("coffee machine",),
    "heat up leftovers": ("microwave",),
    "hang up my coat": ("coat rack",),
    "check what time it is": ("clock",),
    "put away my shoes": ("shoe rack",),
    "wash the dishes without scrubbing by hand": ("dishwasher",),
    "check my appearance": ("mirror",),
    "work on a computer": ("computer monitor", "laptop"),
    "watch a movie": ("tv",),
    "put my feet up": ("ottoman",),
}
# Colour words too close to tell apart in a render: never the "no" of a colour check.
CONFUSABLE_COLORS: dict[str, set[str]] = {
    "white": {"cream", "silver", "beige"}, "cream": {"white", "beige"}, "beige": {"cream", "white"},
    "grey": {"silver"}, "silver": {"grey", "white"}, "brown": {"dark brown"}, "dark brown": {"brown", "black"},
    "black": {"dark brown", "navy"}, "navy": {"black", "blue"}, "blue": {"navy", "light blue"},
    "light blue": {"blue"}, "gold": {"yellow"}, "yellow": {"gold"},
}
STATE_PHRASES = {"open": "open", "closed": "closed", "on": "turned on", "off": "turned off", "full": "full", "empty": "empty"}
COUNT_CLASSES = ("0", "1", "2", "3+")


@dataclass
class Draft:
    """A question before it becomes an A-EQA item."""

    question: str
    answer: str
    category: str
    template: str
    klass: str  # the object class the question is about (A-EQA's ``class``)
    objects: list[ObjectInstance] = field(default_factory=list)  # what shows the answer
    rooms: list[Room] = field(default_factory=list)  # rooms to look through (negatives, counts of 0)
    extra: list[str] = field(default_factory=list)  # other accepted answers


class AnswerBalancer:
    """Which answer class a template's next question must have: a round robin over the classes,
    offset by the house index and the template (so consecutive houses start at different classes);
    it advances only when a question was made, so classes stay balanced over a benchmark."""

    def __init__(self, house_seed: int) -> None:
        self.offset = int(house_seed) % 1000
        self.uses: dict[str, int] = defaultdict(int)

    def want(self, template: str, classes: tuple[str, ...]) -> str:
        salt = zlib.crc32(template.encode())
        return classes[(self.offset + salt + self.uses[template]) % len(classes)]

    def made(self, template: str) -> None:
        self.uses[template] += 1


def _plural(word: str) -> str:
    if word.endswith(("s", "sh", "ch", "x")):
        return word + "es"
    if word.endswith("y") and word[-2:-1] not in "aeiou":
        return word[:-1] + "ies"
    return word + "s"


def _article(word: str) -> str:
    return ("an " if word[:1] in "aeiou" else "a ") + word


class HouseQuestions:
    """The facts about one house the templates need, and the templates themselves."""

    def __init__(self, house: House, visible: Callable[[ObjectInstance], bool], balancer: AnswerBalancer) -> None:
        self.house = house
        self.vocab = house.vocabulary
        self.visible = visible
        self.balancer = balancer
        types = [r.room_type for r in house.rooms]
        self.unique_rooms = [r for r in house.rooms if types.count(r.room_type) == 1]
        self.present = {o.category for o in house.objects}
        self.templates: dict[str, list[Callable[[np.random.Generator], Draft | None]]] = {
            "object localization": [self.where_is, self.is_in_room],
            "attribute recognition": [self.what_color, self.is_color],
            "world knowledge": [self.anything_to, self.how_many_rooms],
            "object state recognition": [self.is_state, self.which_state],
            "object recognition": [self.what_is_on, self.is_there_in_room],
            "spatial understanding": [self.how_many_in_room, self.how_many_in_house],
            "functional reasoning": [self.where_can_i],
        }

    # ------------------------------------------------------------------------------------ helpers
    def in_room(self, room: Room, category: str | None = None) -> list[ObjectInstance]:
        return [o for o in self.house.objects if o.room_id == room.room_id and (category is None or o.category == category)]

    def room_of(self, obj: ObjectInstance) -> Room:
        return self.house.rooms[obj.room_id]

    def by_room(self, obj: ObjectInstance) -> str | None:
        """"the cabinet in the office" when that names exactly one instance, else None."""
        room = self.room_of(obj)
        if room in self.unique_rooms and len(self.in_room(room, obj.category)) == 1:
            return f"the {obj.category} in the {room.room_type}"
        return None

    def by_color(self, obj: ObjectInstance) -> str | None:
        same = [o for o in self.house.objects if o.category == obj.category and o.color == obj.color]
        return f"the {obj.color} {obj.category}" if len(same) == 1 else None

    def name(self, obj: ObjectInstance, rng: np.random.Generator) -> str | None:
        options = [n for n in (self.by_room(obj), self.by_color(obj)) if n]
        return options[int(rng.integers(len(options)))] if options else None

    def pick(self, rng: np.random.Generator, items: list[Any]) -> Any:
        return items[int(rng.integers(len(items)))] if items else None

    def seen(self, objs: list[ObjectInstance]) -> list[ObjectInstance]:
        return [o for o in objs if self.visible(o)]

    def typical_room(self, category: str) -> str | None:
        rooms = self.vocab.category(category).rooms
        return max(rooms, key=lambda r: rooms[r][0]) if rooms else None

    def shows_color(self, category: str) -> bool:
        """Whether the category's main colour covers most of its recipe (a tv's body is dark
        whatever its catalogue colour) and no state recolours it (a lit lamp shade)."""
        spec = self.vocab.category(category)
        if category in STATEFUL and STATEFUL[category].effect == "shade":
            return False
        volume: dict[str, float] = defaultdict(float)
        for part in self.vocab.recipes[spec.recipe]:
            volume[part.role] += float(np.prod(part.size))
        return volume["p"] >= 0.5 * sum(volume.values())

    # ---------------------------------------------------------------------- object localization
    def where_is(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("where_is", ("typical", "atypical"))
        pool = []
        for o in self.seen(self.house.objects):
            room = self.room_of(o)
            if room not in self.unique_rooms or room.is_corridor or not self.by_color(o):
                continue
            if (self.typical_room(o.category) == room.room_type) == (want == "typical"):
                pool.append(o)
        o = self.pick(rng, pool)
        if o is None:
            return None
        room = self.room_of(o).room_type
        return Draft(f"Where is {self.by_color(o)}?", f"In the {room}", "object localization", "where_is",
                     o.category, [o], extra=[room])

    def is_in_room(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("is_in_room", ("yes", "no"))
        o = self.pick(rng, [x for x in self.seen(self.house.objects) if self.by_color(x)])
        if o is None:
            return None
        if want == "yes":
            room = self.room_of(o)
            if room not in self.unique_rooms:
                return None
            return Draft(f"Is {self.by_color(o)} in the {room.room_type}?", "yes", "object localization", "is_in_room",
                         o.category, [o])
        priors = self.vocab.category(o.category).rooms
        others = [r for r in self.unique_rooms if r.room_id != o.room_id and r.room_type in priors]
        room = self.pick(rng, others)
        if room is None:
            return None
        return Draft(f"Is {self.by_color(o)} in the {room.room_type}?", "no", "object localization", "is_in_room",
                     o.category, [o], [room])

    # -------------------------------------------------------------------- attribute recognition
    def what_color(self, rng: np.random.Generator) -> Draft | None:
        pool = [o for o in self.seen(self.house.objects) if self.by_room(o) and self.shows_color(o.category)]
        o = self.pick(rng, pool)
        if o is None:
            return None
        return Draft(f"What color is {self.by_room(o)}?", o.color, "attribute recognition", "what_color", o.category, [o])

    def is_color(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("is_color", ("yes", "no"))
        pool = [o for o in self.seen(self.house.objects) if self.by_room(o) and self.shows_color(o.category)]
        o = self.pick(rng, pool)
        if o is None:
            return None
        asked = o.color
        if want == "no":
            palette = [c for c in self.vocab.category(o.category).colors
                       if c != o.color and c not in CONFUSABLE_COLORS.get(o.color, set())]
            asked = self.pick(rng, palette)
            if asked is None:
                return None
        return Draft(f"Is {self.by_room(o)} {asked}?", want, "attribute recognition", "is_color", o.category, [o])

    # -------------------------------------------------------------------------- world knowledge
    def anything_to(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("anything_to", ("yes", "no"))
        options = []
        for purpose, cats in PURPOSES.items():
            objs = [o for o in self.house.objects if o.category in cats]
            if want == "yes" and objs and all(self.visible(o) for o in objs):
                options.append((purpose, objs))
            elif want == "no" and not objs:
                options.append((purpose, []))
        choice = self.pick(rng, options)
        if choice is None:
            return None
        purpose, objs = choice
        q = f"Is there anything in this house I could use to {purpose}?"
        rooms = [] if objs else [r for r in self.house.rooms]
        return Draft(q, want, "world knowledge", "anything_to", PURPOSES[purpose][0], objs, rooms)

    def how_many_rooms(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("how_many_rooms", ("0", "1", "2+"))
        options = []
        for kind in sorted(k for k in self.vocab.rooms if k != "hallway"):
            rooms = [r for r in self.house.rooms if r.room_type == kind]
            if ("2+" if len(rooms) >= 2 else str(len(rooms))) == want:
                options.append((kind, rooms))
        choice = self.pick(rng, options)
        if choice is None:
            return None
        kind, rooms = choice
        n = len(rooms)
        q = f"How many {_plural(kind)} does this house have?"
        return Draft(q, str(n), "world knowledge", "how_many_rooms", kind, [], rooms if n else list(self.house.rooms),
                     extra=[NUMBER_WORDS[n]] if n < len(NUMBER_WORDS) else [])

    # ----------------------------------------------------------------- object state recognition
    def _stateful(self, rng: np.random.Generator, want_first: bool | None) -> tuple[ObjectInstance, str, str] | None:
        pool = []
        for o in self.seen(self.house.objects):
            state = object_state(self.house.seed, o.instance_id, o.category)
            if state is None or self.name(o, rng) is None:
                continue
            if want_first is None or (state == STATEFUL[o.category].states[0]) == want_first:
                pool.append(o)
        o = self.pick(rng, pool)
        if o is None:
            return None
        return o, str(object_state(self.house.seed, o.instance_id, o.category)), str(self.name(o, rng))

    def is_state(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("is_state", ("yes", "no"))
        found = self._stateful(rng, None)
        if found is None:
            return None
        o, state, name = found
        pair = STATEFUL[o.category].states
        asked = state if want == "yes" else pair[1 - pair.index(state)]
        q = f"Is {name} {STATE_PHRASES[asked]}?"
        return Draft(q, want, "object state recognition", "is_state", o.category, [o])

    def which_state(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("which_state", ("first", "second"))
        found = self._stateful(rng, want == "first")
        if found is None:
            return None
        o, state, name = found
        a, b = STATEFUL[o.category].states
        if rng.random() < 0.5:
            a, b = b, a  # the true state is first in the wording as often as second
        verb = "turned on or off" if {a, b} == {"on", "off"} else f"{a} or {b}"
        q = f"Is {name} {verb}?"
        return Draft(q, STATE_PHRASES[state].capitalize(), "object state recognition", "which_state", o.category, [o],
                     extra=[state])

    # ----------------------------------------------------------------------- object recognition
    def what_is_on(self, rng: np.random.Generator) -> Draft | None:
        pool = []
        for support in self.house.objects:
            on = [o for o in self.house.objects if o.parent == support.instance_id and o.placement == "surface"]
            if len(on) == 1 and self.by_room(support) and self.visible(on[0]):
                pool.append((support, on[0]))
        choice = self.pick(rng, pool)
        if choice is None:
            return None
        support, o = choice
        syn = list(self.vocab.category(o.category).synonyms)
        return Draft(f"What is on {self.by_room(support)}?", _article(o.category), "object recognition", "what_is_on",
                     o.category, [o], extra=[o.category, f"a {o.color} {o.category}", *syn])

    def is_there_in_room(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("is_there_in_room", ("yes", "no"))
        room = self.pick(rng, [r for r in self.unique_rooms if not r.is_corridor])
        if room is None:
            return None
        here = {o.category for o in self.in_room(room)}
        plausible = [c for c, spec in self.vocab.categories.items() if room.room_type in spec.rooms]
        if want == "yes":
            cats = [c for c in sorted(here) if c in plausible and all(self.visible(o) for o in self.in_room(room, c))]
            cat = self.pick(rng, cats)
            objs = self.in_room(room, cat) if cat else []
            rooms: list[Room] = []
        else:
            cat = self.pick(rng, sorted(c for c in plausible if c not in here))
            objs, rooms = [], [room]
        if cat is None:
            return None
        return Draft(f"Is there {_article(cat)} in the {room.room_type}?", want, "object recognition", "is_there_in_room",
                     cat, objs, rooms)

    # -------------------------------------------------------------------- spatial understanding
    def how_many_in_room(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("how_many_in_room", COUNT_CLASSES)
        options = []
        for room in self.unique_rooms:
            if room.is_corridor:
                continue
            for cat, spec in self.vocab.categories.items():
                objs = self.in_room(room, cat)
                n = len(objs)
                cls = "3+" if n >= 3 else str(n)
                if cls == want and (n > 0 or room.room_type in spec.rooms) and all(self.visible(o) for o in objs):
                    options.append((room, cat, objs))
        choice = self.pick(rng, options)
        if choice is None:
            return None
        room, cat, objs = choice
        n = len(objs)
        return Draft(f"How many {_plural(cat)} are there in the {room.room_type}?", str(n), "spatial understanding",
                     "how_many_in_room", cat, objs, [] if objs else [room], extra=[NUMBER_WORDS[n]] if n < len(NUMBER_WORDS) else [])

    def how_many_in_house(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("how_many_in_house", ("1", "2", "3+"))
        options = []
        for cat in sorted(self.present):
            objs = self.house.objects_of(cat)
            cls = "3+" if len(objs) >= 3 else str(len(objs))
            if cls == want and all(self.visible(o) for o in objs):
                options.append((cat, objs))
        choice = self.pick(rng, options)
        if choice is None:
            return None
        cat, objs = choice
        n = len(objs)
        return Draft(f"How many {_plural(cat)} are there in the house?", str(n), "spatial understanding",
                     "how_many_in_house", cat, objs, extra=[NUMBER_WORDS[n]] if n < len(NUMBER_WORDS) else [])

    # --------------------------------------------------------------------- functional reasoning
    def where_can_i(self, rng: np.random.Generator) -> Draft | None:
        want = self.balancer.want("where_can_i", ("typical", "atypical"))
        options = []
        for purpose, cats in PURPOSES.items():
            objs = [o for o in self.house.objects if o.category in cats]
            if len(objs) != 1 or not self.visible(objs[0]):
                continue
            room = self.room_of(objs[0])
            if room not in self.unique_rooms or room.is_corridor:
                continue
            if (self.typical_room(objs[0].category) == room.room_type) == (want == "typical"):
                options.append((purpose, objs[0], room))
        choice = self.pick(rng, options)
        if choice is None:
            return None
        purpose, o, room = choice
        return Draft(f"Where in this house can I {purpose}?", f"In the {room.room_type}", "functional reasoning",
                     "where_can_i", o.category, [o], extra=[room.room_type, f"at the {o.category} in the {room.room_type}"])

    # ---------------------------------------------------------------------------------- drawing
    def draw(self, rng: np.random.Generator, tries: int = 6) -> Draft | None:
        """One question: a category in A-EQA's shares, then its templates (up to ``tries`` draws, so
        a category whose templates often find nothing fitting keeps its share)."""
        cats = list(CATEGORY_SHARES)
        p = np.array([CATEGORY_SHARES[c] for c in cats], dtype=np.float64)
        category = cats[int(rng.choice(len(cats), p=p / p.sum()))]
        options = self.templates[category]
        for _ in range(tries):
            draft = options[int(rng.integers(len(options)))](rng)
            if draft is not None:
                self.balancer.made(draft.template)
                return draft
        return None


TEMPLATES: dict[str, str] = {  # template → category (for tables and tests)
    "where_is": "object localization", "is_in_room": "object localization",
    "what_color": "attribute recognition", "is_color": "attribute recognition",
    "anything_to": "world knowledge", "how_many_rooms": "world knowledge",
    "is_state": "object state recognition", "which_state": "object state recognition",
    "what_is_on": "object recognition", "is_there_in_room": "object recognition",
    "how_many_in_room": "spatial understanding", "how_many_in_house": "spatial understanding",
    "where_can_i": "functional reasoning",
}
