"""Robust parsing of model answers into typed values — the part 3D-Mem did with fragile string splits.

Every parser takes arbitrary text and returns a :class:`Parsed`: ``value`` is None when the answer is
unusable (the backend then re-asks, then falls back), otherwise ``status`` is ``"parsed"`` (clean
JSON, nothing changed) or ``"repaired"`` (usable after a fix: code fences or prose stripped, single
quotes, NaN, trailing commas, out-of-range ids dropped, missing scores filled, scale rescaled …), and
``notes`` says what was fixed. Parsers never raise on any input text (property-tested).
"""

from __future__ import annotations

import ast
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

T = TypeVar("T")

MAX_TEXT_CHARS = 200_000  # longer answers are truncated before parsing (bounded work on garbage)

_FENCE = re.compile(r"```(?:[a-zA-Z0-9_+-]*)?\s*(.*?)```", re.DOTALL)
_TRAILING_COMMA = re.compile(r",\s*([}\]])")
_NONFINITE = re.compile(r"(?<![\w\"'])(-?Infinity|-?inf|NaN|nan)(?![\w\"'])")
_INT = re.compile(r"-?\d+")
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


@dataclass
class Parsed(Generic[T]):
    value: T | None
    status: str = "parsed"  # parsed | repaired (meaningless when value is None)
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.value is not None

    @property
    def error(self) -> str:
        return "; ".join(self.notes)


def _fail(note: str) -> Parsed[Any]:
    return Parsed(None, "repaired", [note])


# --------------------------------------------------------------------------------------------------
# JSON extraction
# --------------------------------------------------------------------------------------------------


def _balanced_spans(text: str) -> list[str]:
    """Top-level ``{...}`` / ``[...]`` spans, string-aware (quotes of either kind), in order."""
    spans: list[str] = []
    depth, start, quote, escape, prev = 0, -1, "", False, ""
    for i, ch in enumerate(text):
        if not quote and not ch.isspace():
            last, prev = prev, ch
        else:
            last = prev
        if quote:
            if escape:
                escape = False
            elif ch == "\\":
                escape = True
            elif ch == quote:
                quote = ""
            continue
        if ch in "\"'" and depth > 0:
            # an apostrophe inside prose ("frontier's") must not open a string: only treat a quote as
            # opening when it follows a JSON delimiter
            if (last and last in "{[,:") or ch == '"':
                quote = ch
            continue
        if ch in "{[":
            if depth == 0:
                start = i
            depth += 1
        elif ch in "}]" and depth > 0:
            depth -= 1
            if depth == 0 and start >= 0:
                spans.append(text[start : i + 1])
                start = -1
    return spans


def _loads_lenient(candidate: str) -> tuple[Any, list[str]] | None:
    """json.loads, then fixes for NaN/Infinity, trailing commas, Python literals / single quotes."""
    try:
        return json.loads(candidate), []
    except (ValueError, RecursionError):
        pass
    notes: list[str] = []
    fixed = _NONFINITE.sub("null", candidate)
    if fixed != candidate:
        notes.append("non-finite numbers replaced by null")
    no_commas = _TRAILING_COMMA.sub(r"\1", fixed)
    if no_commas != fixed:
        notes.append("trailing commas removed")
    try:
        return json.loads(no_commas), notes
    except (ValueError, RecursionError):
        pass
    try:
        value = ast.literal_eval(no_commas)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        pyish = re.sub(r"\btrue\b", "True", re.sub(r"\bfalse\b", "False", re.sub(r"\bnull\b", "None", no_commas)))
        try:
            value = ast.literal_eval(pyish)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            return None
    if isinstance(value, (dict, list)):
        return value, notes + ["python-literal syntax (single quotes) accepted"]
    return None


def extract_json(text: Any) -> Parsed[Any]:
    """The first JSON object/array in a model answer, tolerating fences, prose and sloppy syntax."""
    if not isinstance(text, str):
        return _fail(f"answer is {type(text).__name__}, not text")
    text = text[:MAX_TEXT_CHARS].strip()
    if not text:
        return _fail("empty answer")
    direct = _loads_lenient(text) if text[0] in "{[" else None
    if direct is not None and isinstance(direct[0], (dict, list)):
        return Parsed(direct[0], "repaired" if direct[1] else "parsed", direct[1])
    candidates: list[tuple[str, str]] = []
    for block in _FENCE.findall(text):
        candidates.append((block.strip(), "code fence stripped"))
    candidates.extend((span, "prose around the JSON ignored") for span in _balanced_spans(text))
    for candidate, note in candidates:
        if not candidate or candidate[0] not in "{[":
            continue
        got = _loads_lenient(candidate)
        if got is not None and isinstance(got[0], (dict, list)):
            return Parsed(got[0], "repaired", [note, *got[1]])
    return _fail("no JSON object found in the answer")


# --------------------------------------------------------------------------------------------------
# Field helpers
# --------------------------------------------------------------------------------------------------


def _as_float(value: Any) -> float | None:
    """A finite float from a number, a numeric string ("0.8", "8/10", "80%"), else None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, str):
        s = value.strip()
        m = re.fullmatch(r"(-?\d+(?:\.\d+)?)\s*/\s*(\d+(?:\.\d+)?)", s)
        if m and float(m.group(2)) > 0:
            return float(m.group(1)) / float(m.group(2))
        m = re.fullmatch(r"(-?\d+(?:\.\d+)?)\s*%", s)
        if m:
            return float(m.group(1)) / 100.0
        try:
            f = float(s)
        except ValueError:
            return None
        return f if math.isfinite(f) else None
    return None


def _as_int(value: Any) -> int | None:
    """An id from 3, 3.0, "3", "frontier 3", "F3", "#3"."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, float) and math.isfinite(value) and value == int(value):
        return int(value)
    if isinstance(value, str):
        m = _INT.search(value)
        if m and len(m.group(0)) <= 12:
            return int(m.group(0))
    return None


def _as_bool(value: Any) -> bool | None:
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value in (0, 1):
        return bool(value)
    if isinstance(value, str):
        s = value.strip().lower()
        if s in ("true", "yes", "y", "found", "1"):
            return True
        if s in ("false", "no", "n", "not found", "0", "none"):
            return False
    return None


def _get(d: dict[str, Any], *names: str) -> Any:
    lowered = {str(k).strip().lower(): v for k, v in d.items()}
    for name in names:
        if name in lowered:
            return lowered[name]
    return None


def _as_text_list(value: Any) -> list[str]:
    if value is None:
        return []
    if isinstance(value, str):
        parts = [p.strip(" -•*\t") for p in re.split(r"[\n;]+", value)]
        return [p for p in parts if p]
    if isinstance(value, (list, tuple)):
        out: list[str] = []
        for item in value:
            if isinstance(item, (str, int, float)) and not isinstance(item, bool):
                s = str(item).strip()
                if s:
                    out.append(s)
            elif isinstance(item, dict):
                out.append(json.dumps(item, sort_keys=True)[:300])
        return out
    return [str(value)[:300]]


# --------------------------------------------------------------------------------------------------
# Frontier scores
# --------------------------------------------------------------------------------------------------


@dataclass
class ScoresValue:
    scores: dict[int, float]
    reasons: dict[int, str]
    rationale: str = ""


_LINE_SCORE = re.compile(
    r"(?:frontier|region|f|id)\s*#?\s*(\d{1,9})\s*[\]\)]?\s*(?:[:=\-–]|score\s*[:=]?|has\s+(?:a\s+)?score\s+(?:of\s+)?)\s*"
    r"(-?\d+(?:\.\d+)?(?:\s*/\s*\d+(?:\.\d+)?)?%?)",
    re.IGNORECASE,
)


_META_KEYS = {"rationale", "reasoning", "explanation", "thought", "thoughts", "notes", "summary", "best"}


def _score_items(data: Any) -> list[tuple[Any, Any, Any]]:
    """(id, score, reason) triples from the answer shapes models actually produce."""
    items: list[tuple[Any, Any, Any]] = []
    if isinstance(data, dict):
        inner = _get(data, "scores", "frontiers", "frontier_scores", "results", "ratings")
        if inner is not None and not isinstance(inner, (int, float, str)):
            items = _score_items(inner)
            if items:
                return items
        for key, val in data.items():
            if str(key).strip().lower() in _META_KEYS:
                continue
            if isinstance(val, dict):
                items.append((key, _get(val, "score", "s_sem", "value", "relevance"), _get(val, "reason", "why")))
            else:
                items.append((key, val, None))
        return items
    if isinstance(data, list):
        for pos, entry in enumerate(data):
            if isinstance(entry, dict):
                fid = _get(entry, "id", "frontier_id", "frontier", "region_id", "region", "index")
                items.append(
                    (fid, _get(entry, "score", "s_sem", "value", "relevance"), _get(entry, "reason", "why", "rationale"))
                )
            elif isinstance(entry, (list, tuple)) and len(entry) >= 2:
                items.append((entry[0], entry[1], entry[2] if len(entry) > 2 else None))
            elif isinstance(entry, (int, float)) and not isinstance(entry, bool):
                items.append((("#pos", pos), entry, None))
    return items


def parse_frontier_scores(text: Any, frontier_ids: list[int]) -> Parsed[ScoresValue]:
    """Scores in [0, 1] for exactly ``frontier_ids``.

    Repairs (status "repaired"): ids not in the request dropped; a 0–10 or 0–100 scale divided down;
    values outside [0, 1] clipped; a bare list of numbers read in frontier order when its length
    matches; "Frontier 3: 0.8" lines read when there is no JSON; missing frontiers given the lowest
    score the model gave (a model that skips a frontier did not rate it). No usable score → value None.
    """
    try:
        return _parse_frontier_scores(text, [int(i) for i in frontier_ids])
    except (ValueError, TypeError, RecursionError, OverflowError) as exc:  # defensive: never raise
        return _fail(f"unparseable scores ({type(exc).__name__})")


def _parse_frontier_scores(text: Any, ids: list[int]) -> Parsed[ScoresValue]:
    if not ids:
        return Parsed(ScoresValue({}, {}), "parsed")
    got = extract_json(text)
    notes = list(got.notes)
    status = got.status
    raw: list[tuple[Any, Any, Any]] = _score_items(got.value) if got.ok else []
    rationale = ""
    if got.ok and isinstance(got.value, dict):
        r = _get(got.value, "rationale", "reasoning", "explanation", "thought")
        rationale = r if isinstance(r, str) else ""
    if not raw and isinstance(text, str):
        raw = [(m.group(1), m.group(2), None) for m in _LINE_SCORE.finditer(text[:MAX_TEXT_CHARS])]
        if raw:
            status, notes = "repaired", ["scores read from prose lines"]
    if not raw:
        return _fail(notes[0] if notes else "no scores in the answer")
    positional = all(isinstance(k, tuple) for k, _, _ in raw)
    scores: dict[int, float] = {}
    reasons: dict[int, str] = {}
    dropped: list[str] = []
    for n, (key, val, why) in enumerate(raw):
        if positional:
            if len(raw) != len(ids):
                return _fail(f"{len(raw)} unlabelled scores for {len(ids)} frontiers")
            fid: int | None = ids[n]
        else:
            fid = _as_int(key) if not isinstance(key, tuple) else None
        score = _as_float(val)
        if fid is None or fid not in ids:
            dropped.append(str(key)[:20])
            continue
        if score is None:
            continue
        if not isinstance(val, (int, float)):
            status, notes = "repaired", notes + ["a score given as text"]
        scores[fid] = score
        if isinstance(why, str) and why.strip():
            reasons[fid] = why.strip()[:500]
    if positional:
        status, notes = "repaired", notes + ["unlabelled scores read in frontier order"]
    if dropped:
        status, notes = "repaired", notes + [f"ids not among the frontiers dropped: {', '.join(dropped[:5])}"]
    if not scores:
        return _fail("no finite score for any requested frontier")
    top = max(scores.values())
    if top > 1.0:
        scale = 10.0 if top <= 10.0 else 100.0
        scores = {k: v / scale for k, v in scores.items()}
        status, notes = "repaired", notes + [f"scores on a 0-{scale:g} scale rescaled"]
    if any(v < 0.0 or v > 1.0 for v in scores.values()):
        scores = {k: min(1.0, max(0.0, v)) for k, v in scores.items()}
        status, notes = "repaired", notes + ["scores clipped to [0, 1]"]
    missing = [i for i in ids if i not in scores]
    if missing:
        floor = min(scores.values())
        for i in missing:
            scores[i] = floor
        status, notes = "repaired", notes + [f"missing frontiers {missing[:8]} given the lowest score {floor:.2f}"]
    ordered = {i: float(scores[i]) for i in ids}
    return Parsed(ScoresValue(ordered, reasons, rationale[:1000]), status, notes)


# --------------------------------------------------------------------------------------------------
# Target check
# --------------------------------------------------------------------------------------------------


@dataclass
class TargetValue:
    found: bool
    object_id: int | None
    confidence: float
    reason: str = ""


def parse_target_check(text: Any, object_ids: list[int]) -> Parsed[TargetValue]:
    """``{"found": bool, "object_id": int|null, "confidence": 0..1}``; a found id must be in the map."""
    try:
        return _parse_target(text, {int(i) for i in object_ids})
    except (ValueError, TypeError, RecursionError, OverflowError) as exc:
        return _fail(f"unparseable target check ({type(exc).__name__})")


def _parse_target(text: Any, ids: set[int]) -> Parsed[TargetValue]:
    got = extract_json(text)
    if not got.ok or not isinstance(got.value, dict):
        return _fail(got.error or "target check answer is not a JSON object")
    d = got.value
    status, notes = got.status, list(got.notes)
    found = _as_bool(_get(d, "found", "target_found", "localized", "is_localized", "present"))
    oid_raw = _get(d, "object_id", "id", "object", "target_id")
    oid = _as_int(oid_raw) if oid_raw is not None else None
    if found is None:
        if oid is None:
            return _fail("answer says neither found nor an object id")
        found = True
        status, notes = "repaired", notes + ["found inferred from the object id"]
    conf = _as_float(_get(d, "confidence", "certainty", "probability"))
    conf = 1.0 if conf is None and found else (0.0 if conf is None else conf)
    if conf > 1.0:
        conf = conf / 100.0 if conf <= 100.0 else 1.0
        status, notes = "repaired", notes + ["confidence rescaled"]
    conf = min(1.0, max(0.0, conf))
    reason = _get(d, "reason", "rationale", "why")
    reason = reason[:500] if isinstance(reason, str) else ""
    if not found:
        return Parsed(TargetValue(False, None, conf, reason), status, notes)
    if oid is None or oid not in ids:
        return _fail(f"object id {oid_raw!r} is not an object of the map")
    return Parsed(TargetValue(True, oid, conf, reason), status, notes)


# --------------------------------------------------------------------------------------------------
# Reflection, summary, answer, judge
# --------------------------------------------------------------------------------------------------


@dataclass
class ReflectionValue:
    avoid: list[str]
    try_next: list[str]
    evidence: str
    avoid_regions: list[tuple[float, float, float]]
    try_frontier_ids: list[int]


_SECTION = re.compile(r"^\s*[*#\-]*\s*(avoid|try|evidence)\s*[*]*\s*[:\-]\s*(.*)$", re.IGNORECASE | re.MULTILINE)


def _regions(value: Any) -> list[tuple[float, float, float]]:
    out: list[tuple[float, float, float]] = []
    if not isinstance(value, list):
        return out
    for item in value[:20]:
        if isinstance(item, dict):
            x, z = _as_float(_get(item, "x")), _as_float(_get(item, "z", "y"))
            r = _as_float(_get(item, "radius", "r"))
        elif isinstance(item, (list, tuple)) and len(item) >= 2:
            x, z = _as_float(item[0]), _as_float(item[1])
            r = _as_float(item[2]) if len(item) > 2 else None
        else:
            continue
        if x is None or z is None:
            continue
        r = 1.5 if r is None or r <= 0 else min(r, 20.0)
        out.append((x, z, r))
    return out


def _frontier_ids_in(value: Any, valid: set[int] | None) -> list[int]:
    ids: list[int] = []
    items = value if isinstance(value, list) else [value] if value is not None else []
    for item in items[:20]:
        i = _as_int(item)
        if i is not None and (valid is None or i in valid) and i not in ids:
            ids.append(i)
    return ids


def parse_reflection(text: Any, frontier_ids: list[int] | None = None) -> Parsed[ReflectionValue]:
    """``{"avoid": [...], "try": [...], "evidence": str, "avoid_regions": [[x, z, r]], "try_frontier_ids": [..]}``
    or "Avoid: … / Try: … / Evidence: …" prose (repaired). Nothing in any field → value None."""
    valid = {int(i) for i in frontier_ids} if frontier_ids is not None else None
    try:
        return _parse_reflection(text, valid)
    except (ValueError, TypeError, RecursionError, OverflowError) as exc:
        return _fail(f"unparseable reflection ({type(exc).__name__})")


def _parse_reflection(text: Any, valid: set[int] | None) -> Parsed[ReflectionValue]:
    got = extract_json(text)
    if got.ok and isinstance(got.value, dict):
        d = got.value
        avoid = _as_text_list(_get(d, "avoid"))
        attempt = _as_text_list(_get(d, "try", "try_next"))
        ev = _get(d, "evidence")
        evidence = ev.strip()[:1000] if isinstance(ev, str) else " ".join(_as_text_list(ev))[:1000]
        regions = _regions(_get(d, "avoid_regions"))
        tids = _frontier_ids_in(_get(d, "try_frontier_ids", "try_frontiers"), valid)
        status, notes = got.status, list(got.notes)
    elif isinstance(text, str):
        sections: dict[str, list[str]] = {"avoid": [], "try": [], "evidence": []}
        for m in _SECTION.finditer(text[:MAX_TEXT_CHARS]):
            sections[m.group(1).lower()].extend(_as_text_list(m.group(2)))
        avoid, attempt = sections["avoid"], sections["try"]
        evidence = " ".join(sections["evidence"])[:1000]
        regions, tids = [], []
        status, notes = "repaired", ["Avoid/Try/Evidence read from prose"]
    else:
        return _fail("reflection answer is not text")
    if not tids:
        tids = [int(m) for t in attempt for m in re.findall(r"frontier\s*#?\s*(\d{1,9})", t, re.IGNORECASE)]
        tids = [i for i in dict.fromkeys(tids) if valid is None or i in valid]
    if not (avoid or attempt or evidence):
        return _fail("reflection has no Avoid, Try or Evidence")
    return Parsed(ReflectionValue(avoid[:10], attempt[:10], evidence, regions, tids[:10]), status, notes)


def parse_text_field(text: Any, *keys: str, max_chars: int = 4000) -> Parsed[str]:
    """A text answer: the JSON field among ``keys`` if the answer is JSON, else the stripped prose."""
    if not isinstance(text, str):
        return _fail("answer is not text")
    got = extract_json(text)
    if got.ok and isinstance(got.value, dict):
        value = _get(got.value, *keys)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = str(value)
        if isinstance(value, str) and value.strip():
            return Parsed(value.strip()[:max_chars], got.status, got.notes)
        return _fail(f"JSON answer lacks a non-empty {keys[0]!r}")
    plain = _FENCE.sub(lambda m: m.group(1), text[:MAX_TEXT_CHARS]).strip()
    if not plain:
        return _fail("empty answer")
    return Parsed(plain[:max_chars], "repaired", ["plain text instead of JSON"])


_MARK = re.compile(r"(?:your\s+mark|mark|score|rating)\s*[:=]?\s*(-?\d+(?:\.\d+)?)", re.IGNORECASE)


def parse_judge(text: Any) -> Parsed[int]:
    """LLM-Match mark: ``{"score": n}`` or OpenEQA's "Your mark: n"; clipped to 1..5 (repaired)."""
    if not isinstance(text, str):
        return _fail("answer is not text")
    got = extract_json(text)
    value: float | None = None
    status, notes = "parsed", []
    if got.ok and isinstance(got.value, dict):
        value = _as_float(_get(got.value, "score", "mark", "rating"))
        status, notes = got.status, list(got.notes)
    if value is None:
        m = _MARK.search(text[:MAX_TEXT_CHARS])
        if m is None:
            m = re.fullmatch(r"\s*([1-5])\s*\.?\s*", text[:100])
        if m is None:
            return _fail("no mark in the judge's answer")
        value = _as_float(m.group(1))
        status, notes = ("parsed" if text.strip().lower().startswith("your mark") else "repaired"), ["mark read from text"]
        if value is None:
            return _fail("mark is not a number")
    rounded = round(value)
    if rounded != value or not 1 <= rounded <= 5:
        status, notes = "repaired", notes + [f"mark {value:g} rounded/clipped to 1..5"]
    return Parsed(min(5, max(1, rounded)), status, notes)


REFUSAL = re.compile(r"^\s*(i'?m sorry|i am sorry|i cannot|i can'?t|as an ai|i am unable|i'm unable)", re.IGNORECASE)


def looks_like_refusal(text: str) -> bool:
    return bool(REFUSAL.match(text or ""))
