"""The one boundary for model text: what a model returns is cleaned here, once, before anything reads it.

A model (or the server in front of it) can answer with bytes that are not UTF-8, JSON escapes that
decode to lone surrogates (``"\\ud800"``), NUL and other control characters, or megabytes of text.
Any of these, taken into a reflection's Evidence or a summary, would ride along in every later
prompt, cache key and record, and a lone surrogate makes every later request fail to encode on our
side. So the OpenAI backend passes every answer through :func:`clean_text` (the raw text, before
parsing) and every parsed value through :func:`clean_value` (strings that JSON escapes produced,
lists of any length), and records each repair. Outgoing messages go through :func:`sendable`, so a
request is serialisable by construction whatever text reached the prompt.

Cleaning means: lone surrogates → U+FFFD (the Unicode replacement character), and so are JSON
escapes of lone surrogates (``\\ud800`` → ``\\ufffd``: the parser would otherwise decode them back
into surrogates; valid pairs are kept); NUL, C0 controls other
than tab and newline, DEL and C1 controls dropped; a string longer than its cap cut to the cap; a list
longer than its cap cut to the cap. Nothing else is changed.
"""

from __future__ import annotations

import dataclasses
import re
from collections import Counter
from typing import Any

REPLACEMENT = "\ufffd"

_SURROGATES = re.compile("[\ud800-\udfff]")
_CONTROLS = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f]")  # keeps \t (0x09) and \n (0x0a)
# a JSON \\uXXXX escape of a surrogate (after an even run of backslashes, so a real escape), with
# the low half that would make it a valid pair
_SURROGATE_ESCAPE = re.compile(
    r"(?<!\\)((?:\\\\)*)\\u([dD][89abAB][0-9a-fA-F]{2})(\\u[dD][c-fC-F][0-9a-fA-F]{2})?"
    r"|(?<!\\)((?:\\\\)*)\\u([dD][c-fC-F][0-9a-fA-F]{2})"
)


class Repairs:
    """What cleaning changed, counted by kind, rendered as one note (``"2 invalid Unicode …"``)."""

    def __init__(self) -> None:
        self._counts: Counter[str] = Counter()

    def add(self, kind: str, n: int = 1) -> None:
        if n:
            self._counts[kind] += n

    def __bool__(self) -> bool:
        return bool(self._counts)

    def notes(self) -> list[str]:
        """One note per kind, e.g. ``["model text: 3 lone surrogate(s) replaced"]``."""
        return [f"model text: {n} {kind}" for kind, n in sorted(self._counts.items())]


def _escape_fix(match: re.Match[str], count: list[int]) -> str:
    if match.group(2) is not None and match.group(3) is not None:
        return match.group(0)  # a valid pair (an emoji, say): keep it
    count[0] += 1
    backslashes = match.group(1) if match.group(1) is not None else match.group(4)
    return backslashes + "\\ufffd"


def _clean_chars(text: str, repairs: Repairs) -> str:
    lone_escapes = [0]
    text = _SURROGATE_ESCAPE.sub(lambda m: _escape_fix(m, lone_escapes), text)
    repairs.add("lone surrogate escape(s) replaced", lone_escapes[0])
    text, n_sur = _SURROGATES.subn(REPLACEMENT, text)
    repairs.add("lone surrogate(s) replaced", n_sur)
    text, n_ctl = _CONTROLS.subn("", text)
    repairs.add("control character(s) dropped", n_ctl)
    return text


def clean_text(text: str, max_chars: int, repairs: Repairs | None = None) -> tuple[str, Repairs]:
    """``text`` with invalid characters replaced/dropped and cut to ``max_chars`` characters."""
    repairs = repairs if repairs is not None else Repairs()
    if not isinstance(text, str):
        text = str(text)
    text = _clean_chars(text, repairs)
    if len(text) > max_chars:
        repairs.add(f"string(s) over {max_chars} characters cut")
        text = text[:max_chars]
    return text, repairs


def clean_value(value: Any, max_chars: int, max_items: int, repairs: Repairs | None = None) -> tuple[Any, Repairs]:
    """A parsed answer with every string cleaned (:func:`clean_text`) and every list capped.

    Walks str, list, tuple, dict (keys and values) and dataclass instances (field by field, via
    :func:`dataclasses.replace`); numbers, booleans and None pass unchanged.
    """
    repairs = repairs if repairs is not None else Repairs()
    return _walk(value, max_chars, max_items, repairs), repairs


def _walk(value: Any, max_chars: int, max_items: int, repairs: Repairs) -> Any:
    if isinstance(value, str):
        return clean_text(value, max_chars, repairs)[0]
    if isinstance(value, (list, tuple)):
        if len(value) > max_items:
            repairs.add(f"list(s) over {max_items} items cut")
            value = value[:max_items]
        items = [_walk(v, max_chars, max_items, repairs) for v in value]
        return items if isinstance(value, list) else tuple(items)
    if isinstance(value, dict):  # not capped: the parsers keep only valid keys (one score per frontier)
        return {_walk(k, max_chars, max_items, repairs): _walk(v, max_chars, max_items, repairs) for k, v in value.items()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        changes = {
            f.name: _walk(getattr(value, f.name), max_chars, max_items, repairs)
            for f in dataclasses.fields(value)
            if f.init
        }
        return dataclasses.replace(value, **changes)
    return value


def decode_body(body: bytes) -> tuple[str, Repairs]:
    """An HTTP body as text: UTF-8, invalid byte sequences replaced by U+FFFD (counted)."""
    repairs = Repairs()
    text = body.decode("utf-8", errors="replace")
    if REPLACEMENT in text:
        strict_ok = True
        try:
            body.decode("utf-8")
        except UnicodeDecodeError:
            strict_ok = False
        if not strict_ok:
            repairs.add("invalid UTF-8 byte sequence(s) replaced", text.count(REPLACEMENT))
    return text, repairs


def sendable(value: Any) -> Any:
    """Outgoing messages with every string made encodable (lone surrogates → U+FFFD, controls dropped).

    Our prompts embed text that came from models (reflections, summaries) and from benchmark files;
    whatever slipped through, the request built from the result always encodes as UTF-8 JSON.
    No caps here: the prompt's length is ours to choose.
    """
    if isinstance(value, str):
        return _clean_chars(value, Repairs())
    if isinstance(value, list):
        return [sendable(v) for v in value]
    if isinstance(value, tuple):
        return tuple(sendable(v) for v in value)
    if isinstance(value, dict):
        return {sendable(k): sendable(v) for k, v in value.items()}
    return value
