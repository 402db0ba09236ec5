"""Description goals: the parser (generated-style and real GOAT-Bench ``lang_desc``) and the offline
target check / frontier scoring that use it."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from metanav.reasoning.base import FrontierScoringRequest, TargetCheckRequest
from metanav.reasoning.config import ReasoningConfig
from metanav.reasoning.offline.backend import OfflineBackend
from metanav.reasoning.offline.description_goal import parse_description
from metanav.types import GoalType, Instruction

pytestmark = pytest.mark.timeout(120)


# ------------------------------------------------------------------------------------------ parser


@pytest.mark.parametrize(
    "text, head, colors, materials, size, neighbours, room",
    [
        ("The grey ceramic shower near the rug and the shelf in the bathroom.",
         "shower", ("grey",), ("ceramic",), "", ["rug", "shelf"], "bathroom"),
        ("The large silver wooden stool near the stove and the refrigerator in the kitchen.",
         "stool", ("silver",), ("wooden",), "large", ["stove", "refrigerator"], "kitchen"),
        ("The green plastic bowl on the navy kitchen counter near the bottle and the microwave in the kitchen.",
         "bowl", ("green",), ("plastic",), "", ["kitchen counter", "bottle", "microwave"], "kitchen"),
        (("The small dark brown fabric armchair next to the light blue round table near the speaker, the tv and "
          "the piano in the living room."),
         "armchair", ("dark brown",), ("fabric",), "small", ["round table", "speaker", "tv", "piano"], "living room"),
        ("The black and white printer on the desk.", "printer", ("black", "white"), (), "", ["desk"], ""),
        ("Find the tall white floor lamp beside the sofa.", "floor lamp", ("white",), (), "tall", ["sofa"], ""),
        ("near the window", "", (), (), "", ["window"], ""),
        ("The large white wooden side table near the tv stand in the living room.",
         "side table", ("white",), ("wooden",), "large", ["tv stand"], "living room"),
        ("The mirror left of the door.", "mirror", (), (), "", ["door"], ""),
    ],
)
def test_parser_splits_generated_style_descriptions(text, head, colors, materials, size, neighbours, room):
    goal = parse_description(text)
    assert goal.head == head
    assert goal.colors == colors and goal.materials == materials and goal.size == size
    assert goal.neighbour_nouns == neighbours
    assert goal.room == room


def test_parser_keeps_the_neighbours_colour_off_the_head():
    goal = parse_description("The red cup on the navy kitchen counter.")
    assert goal.colors == ("red",)
    assert goal.neighbours[0].noun == "kitchen counter" and goal.neighbours[0].colors == ("navy",)
    assert goal.neighbours[0].relation == "on"
    assert parse_description("The sofa next to the lamp.").neighbours[0].relation == "next"


def test_parser_drops_parts_of_the_head_from_the_neighbours():
    goal = parse_description("refrigerator with a shattered glass door. it is located to the right of the painting.")
    assert goal.head == "refrigerator"
    assert goal.neighbour_nouns == ["painting"]


def _real_descriptions(root: Path) -> list[tuple[str, str]]:
    out = []
    files = sorted((root / "goat_bench").rglob("*.json.gz"))
    assert files, f"no GOAT-Bench content files under {root / 'goat_bench'}"
    for file in files:
        with gzip.open(file, "rt") as fh:
            data = json.load(fh)
        for instances in data["goals"].values():
            out += [(g["object_category"], g["lang_desc"]) for g in instances if g.get("lang_desc")]
    return out


def test_parser_finds_the_head_of_every_real_goat_description(shared_benchmarks):
    """Every ``lang_desc`` of the real sample (none skipped): the head names the goal's category —
    the category is written in the head ("built-in microwave oven" for microwave), or the head's
    last word is written in the category."""
    descriptions = _real_descriptions(shared_benchmarks)
    assert len(descriptions) >= 10
    wrong = []
    for category, text in descriptions:
        head = parse_description(text).head
        cat_words, head_words = category.lower().split(), head.split()
        fits = bool(head_words) and (
            all(w in head_words for w in cat_words) or head_words[-1] in cat_words
        )
        if not fits:
            wrong.append((category, head, text))
    assert not wrong, wrong


# ---------------------------------------------------------------------------------- target check


@pytest.fixture(scope="module")
def backend():
    return OfflineBackend(ReasoningConfig())


SILVER = (175, 177, 182)
SHOWER = "The grey ceramic shower near the rug and the shelf in the bathroom."
STOOL = "The large silver wooden stool near the stove and the refrigerator in the kitchen."


def _check(backend, text, objects, step=0, episode="ep", subtask=0):
    ins = Instruction(GoalType.DESCRIPTION, text, episode_id=episode, subtask_index=subtask)
    return backend.check_target(TargetCheckRequest(ins, objects, agent_position=np.zeros(3), step=step))


def test_a_mapped_neighbour_is_not_the_head(backend, kit):
    """No shower mapped yet: the rug the description names is where to look, not what to stop at."""
    objects = [kit.make_object(1, "rug", 0.0, 0.0, (120, 75, 40)), kit.make_object(2, "shelf", 1.0, 0.0),
               kit.make_object(3, "toilet", 1.5, 1.0, (235, 235, 235))]
    assert not _check(backend, SHOWER, objects, episode="shower").found
    shower = kit.make_object(4, "shower", 0.8, 0.8, (128, 128, 130))
    tc = _check(backend, SHOWER, [*objects, shower], episode="shower")
    assert tc.found and tc.object_id == 4


def test_the_instance_the_neighbours_describe_wins(backend, kit):
    far_stool = kit.make_object(1, "stool", 0.0, 0.0, SILVER)  # by the sofa, 10 m from the stove
    sofa = kit.make_object(2, "sofa", 1.0, 0.0, (40, 70, 200))
    stove = kit.make_object(3, "stove", 10.0, 0.0)
    fridge = kit.make_object(4, "refrigerator", 11.0, 0.5)
    near_stool = kit.make_object(5, "stool", 10.2, 1.1, SILVER)
    tc = _check(backend, STOOL, [far_stool, sofa, stove, fridge, near_stool], episode="both")
    assert tc.found and tc.object_id == 5


def test_a_contradicted_instance_is_refused_until_its_patience_runs_out(backend, kit):
    """The only stool mapped stands far from the mapped stove and fridge: keep exploring — past
    ``description_patience_steps`` too (its cues contradict), until
    ``description_contradiction_patience_steps``; then stop at the best there is."""
    objects = [kit.make_object(1, "stool", 0.0, 0.0, SILVER), kit.make_object(2, "sofa", 1.0, 0.0),
               kit.make_object(3, "stove", 10.0, 0.0), kit.make_object(4, "refrigerator", 11.0, 0.5)]
    patience = backend.config.description_patience_steps
    final = backend.config.description_contradiction_patience_steps
    assert final > patience  # the defaults give a contradicted instance longer than a merely unconfirmed one
    first = _check(backend, STOOL, objects, step=100, episode="patience", subtask=2)
    assert not first.found
    assert not _check(backend, STOOL, objects, step=100 + patience, episode="patience", subtask=2).found
    assert not _check(backend, STOOL, objects, step=100 + final - 1, episode="patience", subtask=2).found
    late = _check(backend, STOOL, objects, step=100 + final, episode="patience", subtask=2)
    assert late.found and late.object_id == 1
    # a new subtask starts its own count
    assert not _check(backend, STOOL, objects, step=100 + final, episode="patience", subtask=3).found


def test_an_unconfirmed_instance_waits_for_the_shorter_patience(backend, kit):
    """A stool with no cue either way (its colour fits nothing named, nothing named is mapped) is
    taken after ``description_patience_steps``."""
    objects = [kit.make_object(1, "stool", 0.0, 0.0), kit.make_object(2, "sofa", 1.0, 0.0)]
    patience = backend.config.description_patience_steps
    assert not _check(backend, STOOL, objects, step=10, episode="unconfirmed").found
    late = _check(backend, STOOL, objects, step=10 + patience, episode="unconfirmed")
    assert late.found and late.object_id == 1


def test_a_colour_contradiction_is_refused(backend, kit):
    red_shower = kit.make_object(1, "shower", 0.0, 0.0, (200, 30, 30))
    rug = kit.make_object(2, "rug", 0.5, 0.5)
    assert not _check(backend, SHOWER, [red_shower, rug], episode="colour").found
    grey_shower = kit.make_object(3, "shower", 6.0, 0.0, (120, 120, 124))  # the rug beside it is unseen
    shelf = kit.make_object(4, "shelf", 6.5, 0.8)
    tc = _check(backend, SHOWER, [red_shower, rug, grey_shower, shelf], episode="colour")
    assert tc.found and tc.object_id == 3


def test_a_dark_blue_instance_does_not_pass_for_grey(backend, kit):
    """Colours compared in CIELAB: a navy bed (dark, bluish) is no grey bed, a shaded grey one is."""
    text = "The large grey fabric bed near the rug in the bedroom."
    navy = kit.make_object(1, "bed", 0.0, 0.0, (45, 46, 75))
    rug = kit.make_object(2, "rug", 0.8, 0.5)
    assert not _check(backend, text, [navy, rug], episode="navy").found
    grey = kit.make_object(3, "bed", 8.0, 0.0, (108, 108, 110))
    rug2 = kit.make_object(4, "rug", 8.8, 0.5)
    tc = _check(backend, text, [navy, rug, grey, rug2], episode="navy")
    assert tc.found and tc.object_id == 3


def test_a_size_word_picks_among_the_mapped_instances(backend, kit):
    """"small" is against the other mapped radiators: of two white ones, the smaller is taken."""
    text = "The small white metal radiator in the hallway."
    large = kit.make_object(1, "radiator", 0.0, 0.0, (200, 200, 198))
    large.bbox_max = large.bbox_min + np.array([1.1, 0.7, 0.12])
    small = kit.make_object(2, "radiator", 6.0, 0.0, (200, 200, 198))
    small.bbox_max = small.bbox_min + np.array([0.8, 0.5, 0.1])
    tc = _check(backend, text, [large, small], episode="size")
    assert tc.found and tc.object_id == 2
    assert "size fits small" in tc.reason


def test_a_colour_miss_where_the_place_fits_is_taken_after_patience(backend, kit):
    """A black tv whose mapped mean is its blue screen, beside the named tv stand and nightstand: not
    at once (the colour does not fit), but after ``description_patience_steps`` — the two neighbours
    outweigh a mean colour that mixes the object's parts."""
    text = "The black plastic tv on the white tv stand near the nightstand and the picture in the bedroom."
    tv = kit.make_object(1, "tv", 0.0, 0.0, (54, 86, 132))
    objects = [tv, kit.make_object(2, "tv stand", 0.0, 0.3, (230, 230, 228)), kit.make_object(3, "nightstand", 1.2, 0.0)]
    patience = backend.config.description_patience_steps
    assert not _check(backend, text, objects, step=0, episode="tv").found
    late = _check(backend, text, objects, step=patience, episode="tv")
    assert late.found and late.object_id == 1


def test_a_named_neighbour_of_another_colour_is_not_the_one_named(backend, kit):
    """"on the navy kitchen counter": of two green bottles, the one beside a navy counter wins over a
    nearer one beside a white counter (that counter is not the one named)."""
    text = "The green glass bottle on the navy kitchen counter near the stove in the kitchen."
    wrong = kit.make_object(1, "bottle", 0.0, 0.0, (40, 150, 50))
    white = kit.make_object(2, "kitchen counter", 0.0, 0.4, (230, 230, 228))
    right = kit.make_object(3, "bottle", 8.0, 0.0, (40, 150, 50))
    navy = kit.make_object(4, "kitchen counter", 8.0, 0.4, (30, 40, 110))
    tc = _check(backend, text, [wrong, white, right, navy], episode="navy counter")
    assert tc.found and tc.object_id == 3


def test_a_synonym_head_finds_the_category(backend, kit):
    """The head is matched to map categories through the embeddings when not written in them."""
    couch = kit.make_object(1, "sofa", 0.0, 0.0, (40, 70, 200))
    lamp = kit.make_object(2, "lamp", 0.8, 0.3)
    tc = _check(backend, "The blue couch near the lamp.", [couch, lamp], episode="synonym")
    assert tc.found and tc.object_id == 1


def test_bad_description_settings_are_refused():
    with pytest.raises(ValueError, match="description_neighbour_radius_m"):
        OfflineBackend(ReasoningConfig(description_neighbour_radius_m=0.0))
    with pytest.raises(ValueError, match="description_patience_steps"):
        OfflineBackend(ReasoningConfig(description_patience_steps=-1))
    with pytest.raises(ValueError, match="description_contradiction_patience_steps"):
        OfflineBackend(ReasoningConfig(description_patience_steps=30, description_contradiction_patience_steps=20))
    with pytest.raises(ValueError, match="description_color_tolerance"):
        OfflineBackend(ReasoningConfig(description_color_tolerance=-1.0))
    with pytest.raises(ValueError, match="description_size_margin"):
        OfflineBackend(ReasoningConfig(description_size_margin=0.9))


# ------------------------------------------------------------------------------- frontier scoring


def test_named_neighbours_and_room_draw_exploration(backend, kit):
    """For the stool by the stove: a frontier by a stool scores highest, one by the stove next, one
    by the bed (nothing the description names) lowest."""
    objects = [kit.make_object(1, "stove", 0.0, 0.0), kit.make_object(2, "bed", 10.0, 0.0),
               kit.make_object(3, "stool", 0.0, 10.0, SILVER)]
    frontiers = [kit.make_frontier(1, 0.5, 0.0), kit.make_frontier(2, 10.5, 0.0), kit.make_frontier(3, 0.5, 10.0)]
    ins = Instruction(GoalType.DESCRIPTION, STOOL)
    scores, _ = backend.frontier_scores(FrontierScoringRequest(ins, frontiers, objects))
    assert scores[3] > scores[1] > scores[2]
