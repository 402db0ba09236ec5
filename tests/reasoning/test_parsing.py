"""The answer parsers: worked examples of every repair, and hypothesis properties on arbitrary text."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from metanav.reasoning.parsing import (
    extract_json,
    parse_frontier_scores,
    parse_judge,
    parse_reflection,
    parse_target_check,
    parse_text_field,
)

IDS = [3, 5, 8]


@pytest.mark.parametrize(
    "text, expected, status",
    [
        ('{"scores": [{"id": 3, "score": 0.9}, {"id": 5, "score": 0.1}, {"id": 8, "score": 0.4}]}', {3: 0.9, 5: 0.1, 8: 0.4}, "parsed"),
        ('{"scores": {"3": 0.9, "5": 0.1, "8": 0.4}, "rationale": "x"}', {3: 0.9, 5: 0.1, 8: 0.4}, "parsed"),
        ('Here you go:\n```json\n{"3": 0.9, "5": 0.1, "8": 0.4}\n```\nHope this helps!', {3: 0.9, 5: 0.1, 8: 0.4}, "repaired"),
        ('Sure. {"3": 0.9, "5": 0.1, "8": 0.4} These reflect the views.', {3: 0.9, 5: 0.1, 8: 0.4}, "repaired"),
        ("{'3': 0.9, '5': 0.1, '8': 0.4}", {3: 0.9, 5: 0.1, 8: 0.4}, "repaired"),
        ('{"3": 0.9, "5": 0.1, "8": 0.4,}', {3: 0.9, 5: 0.1, 8: 0.4}, "repaired"),
        ('{"3": 0.9, "5": NaN, "8": 0.4}', {3: 0.9, 5: 0.4, 8: 0.4}, "repaired"),  # NaN → missing → lowest
        ('{"3": 0.9, "5": 0.2, "8": 0.4, "11": 1.0, "-1": 0.5}', {3: 0.9, 5: 0.2, 8: 0.4}, "repaired"),
        ('{"3": 0.9}', {3: 0.9, 5: 0.9, 8: 0.9}, "repaired"),  # missing frontiers get the lowest given
        ('{"3": 9, "5": 1, "8": 4}', {3: 0.9, 5: 0.1, 8: 0.4}, "repaired"),  # 0-10 scale
        ('{"3": "90%", "5": "1/10", "8": "0.4"}', {3: 0.9, 5: 0.1, 8: 0.4}, "repaired"),
        ('{"3": 1.7, "5": 0.1, "8": 40}', {3: 0.017, 5: 0.001, 8: 0.4}, "repaired"),  # 0-100 scale
        ("[0.9, 0.1, 0.4]", {3: 0.9, 5: 0.1, 8: 0.4}, "repaired"),
        ("Frontier 3: 0.9\nFrontier 5: 0.1\nfrontier 8 - 0.4", {3: 0.9, 5: 0.1, 8: 0.4}, "repaired"),
        ('{"frontiers": [{"frontier_id": "frontier 3", "score": 0.9}, {"frontier_id": "F5", "score": -2}]}', {3: 0.9, 5: 0.0, 8: 0.0}, "repaired"),
    ],
)
def test_score_repairs(text, expected, status):
    got = parse_frontier_scores(text, IDS)
    assert got.ok, got.error
    assert got.status == status, got.notes
    assert got.value.scores == pytest.approx(expected)
    assert list(got.value.scores) == IDS


@pytest.mark.parametrize(
    "text",
    ["", "   ", "I'm sorry, but I can't help with that.", '{"answer": "left"}', '{"3": "high"}', "[0.1, 0.2]", "null", "{" * 500],
)
def test_unusable_scores(text):
    got = parse_frontier_scores(text, IDS)
    assert not got.ok and got.error


def test_reasons_and_rationale_are_kept():
    got = parse_frontier_scores(
        '{"scores": [{"id": 3, "score": 0.7, "reason": "a sofa is visible"}], "rationale": "living room"}', IDS
    )
    assert got.value.reasons == {3: "a sofa is visible"} and got.value.rationale == "living room"


def test_extract_json_with_apostrophes_in_prose():
    got = extract_json("The frontier's view shows a kitchen: {\"3\": 0.5} (that's my guess)")
    assert got.ok and got.value == {"3": 0.5}


def test_target_check_variants():
    ok = parse_target_check('{"found": true, "object_id": 7, "confidence": 0.8}', [7, 9])
    assert ok.ok and ok.status == "parsed" and ok.value.object_id == 7
    assert parse_target_check('{"found": false, "object_id": null}', [7]).value.found is False
    assert not parse_target_check('{"found": true, "object_id": 42}', [7]).ok  # not in the map → re-ask
    inferred = parse_target_check('{"object_id": "object 9", "confidence": "85%"}', [7, 9])
    assert inferred.value.found and inferred.value.object_id == 9 and inferred.value.confidence == pytest.approx(0.85)
    assert inferred.status == "repaired"
    assert not parse_target_check("The target is the sofa.", [7]).ok


def test_reflection_json_and_prose():
    j = parse_reflection(
        '{"avoid": "the corridor", "try": ["frontier 4", "frontier 9"], "evidence": "no gain", '
        '"avoid_regions": [[1.0, 2.0, 1.5], {"x": 3, "z": 4}], "try_frontier_ids": [4, 99]}',
        [4, 9],
    )
    assert j.ok and j.value.avoid == ["the corridor"] and j.value.try_frontier_ids == [4]
    assert j.value.avoid_regions == [(1.0, 2.0, 1.5), (3.0, 4.0, 1.5)]
    p = parse_reflection("**Avoid:** the hallway at (1, 2)\n**Try:** frontier 9, big opening\nEvidence: gain 0", [4, 9])
    assert p.ok and p.status == "repaired" and p.value.try_frontier_ids == [9] and p.value.evidence == "gain 0"
    assert not parse_reflection('{"avoid": [], "try": [], "evidence": ""}').ok


def test_judge_and_text():
    assert parse_judge("Your mark: 4").value == 4
    assert parse_judge("4").value == 4
    assert parse_judge('{"score": 9}').value == 5
    assert parse_judge("I'd say mark = 2.6").value == 3
    assert not parse_judge("excellent answer").ok
    assert parse_text_field('{"summary": "went west"}', "summary").value == "went west"
    assert parse_text_field("went west", "summary").status == "repaired"
    assert not parse_text_field('{"summary": ""}', "summary").ok
    assert not parse_text_field("  ", "answer").ok


# --------------------------------------------------------------------------------- properties

ids_strategy = st.lists(st.integers(min_value=-5, max_value=10**6), min_size=0, max_size=12, unique=True)
json_leaf = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12)
)
json_like = st.recursive(
    json_leaf,
    lambda children: st.one_of(
        st.lists(children, max_size=6), st.dictionaries(st.one_of(st.text(max_size=8), st.integers().map(str)), children, max_size=6)
    ),
    max_leaves=25,
)


def _check_scores(got, ids):
    if got.ok:
        assert list(got.value.scores) == ids
        for v in got.value.scores.values():
            assert isinstance(v, float) and math.isfinite(v) and 0.0 <= v <= 1.0
    else:
        assert got.error


@settings(max_examples=120, deadline=None)
@given(text=st.text(max_size=400), ids=ids_strategy)
def test_scores_property_arbitrary_text(text, ids):
    _check_scores(parse_frontier_scores(text, ids), ids)


@settings(max_examples=120, deadline=None)
@given(data=json_like, ids=ids_strategy, wrap=st.sampled_from(["{}", "```json\n{}\n```", "Answer: {} done", "{}"]))
def test_scores_property_arbitrary_json(data, ids, wrap):
    text = wrap.replace("{}", json.dumps(data, allow_nan=True))
    _check_scores(parse_frontier_scores(text, ids), ids)


@settings(max_examples=120, deadline=None)
@given(
    entries=st.lists(
        st.tuples(st.integers(min_value=0, max_value=20), st.one_of(st.floats(allow_nan=True), st.integers(), st.text(max_size=5))),
        max_size=10,
    ),
    ids=ids_strategy,
)
def test_scores_property_score_lists(entries, ids):
    text = json.dumps({"scores": [{"id": i, "score": s} for i, s in entries]}, allow_nan=True)
    _check_scores(parse_frontier_scores(text, ids), ids)


@settings(max_examples=120, deadline=None)
@given(text=st.one_of(st.text(max_size=300), json_like.map(lambda d: json.dumps(d, allow_nan=True))))
def test_other_parsers_never_raise(text):
    t = parse_target_check(text, [1, 2, 3])
    if t.ok:
        assert t.value.object_id in (None, 1, 2, 3) and 0.0 <= t.value.confidence <= 1.0
        assert t.value.found == (t.value.object_id is not None)
    r = parse_reflection(text, [1, 2])
    if r.ok:
        assert set(r.value.try_frontier_ids) <= {1, 2}
        assert all(math.isfinite(x) and math.isfinite(z) and rad > 0 for x, z, rad in r.value.avoid_regions)
    j = parse_judge(text)
    if j.ok:
        assert j.value in (1, 2, 3, 4, 5)
    parse_text_field(text, "answer")
    extract_json(text)
