"""What an HTTP 200 from a chat-completions endpoint can be, and what the backend makes of it.

The OpenAI backend reads the raw response itself (the ``openai`` client's ``with_raw_response``)
so that every kind of body is classified here, once:

* a chat completion — the text (cleaned by :mod:`metanav.reasoning.openai.sanitize`) and the token usage;
* a JSON ``{"error": {...}}`` object sent with status 200 (some proxies and servers do this) — a
  server fault: retried when its code says overload / server error / rate limit (or gives no code),
  not retried when it names a client error (bad model, bad request);
* an event stream nobody asked for (``text/event-stream``; we never send ``stream: true``) —
  repaired: the ``delta.content`` pieces are joined into the answer; a stream without any content
  is a server fault (retried);
* a body cut off mid-way (JSON that ends early) — a server fault (retried);
* anything else that is not a completion (HTML, no choices, no text) — a server fault (retried).

Over-long answers (a 2 MB body) are kept, but their text is capped by the backend's
``max_answer_chars`` with a recorded repair before anything parses it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from metanav.reasoning.openai.sanitize import Repairs, decode_body

_CLIENT_ERROR_WORDS = ("invalid", "not found", "not_found", "unknown model", "does not exist", "unauthorized",
                       "permission", "bad request", "unsupported")


class ServerFault(Exception):
    """The server answered 200 but gave no usable completion. ``retry``: worth asking again."""

    def __init__(self, reason: str, retry: bool = True) -> None:
        super().__init__(reason)
        self.reason = reason
        self.retry = retry


@dataclass
class WireCompletion:
    """The answer text of one HTTP response, with the endpoint's token counts and what was repaired."""

    text: str
    prompt_tokens: int | None = None
    completion_tokens: int | None = None
    notes: list[str] = field(default_factory=list)


def read_completion(content_type: str, body: bytes) -> WireCompletion:
    """Classify a 200 body (see the module docstring); raises :class:`ServerFault` when unusable."""
    text, repairs = decode_body(body)
    if "text/event-stream" in (content_type or "").lower():
        return _from_event_stream(text, repairs)
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        stripped = text.strip()
        if stripped[:1] in ("{", "["):
            raise ServerFault(f"body cut off mid-way ({len(body)} bytes of unfinished JSON)") from None
        raise ServerFault(f"malformed response body (not JSON, {len(body)} bytes)") from None
    if not isinstance(data, dict):
        raise ServerFault(f"malformed response body (JSON {type(data).__name__}, not an object)")
    if data.get("error") and not data.get("choices"):
        raise _error_object(data["error"])
    return _from_completion(data, repairs)


def _error_object(error: Any) -> ServerFault:
    """HTTP 200 carrying ``{"error": ...}``: retry server-side trouble, not a refused request."""
    if isinstance(error, dict):
        message = str(error.get("message") or error.get("type") or "no message")
        code = error.get("code", error.get("status"))
    else:
        message, code = str(error), None
    message = message[:200]
    try:
        status = int(code) if code is not None else None
    except (TypeError, ValueError):
        status = None
    client_side = (status is not None and 400 <= status < 500 and status not in (408, 409, 429)) or (
        status is None and any(w in message.lower() for w in _CLIENT_ERROR_WORDS)
    )
    label = f"HTTP 200 with an error object (code {code}): {message}"
    return ServerFault(label, retry=not client_side)


def _usage(data: dict[str, Any]) -> tuple[int | None, int | None]:
    usage = data.get("usage")
    if not isinstance(usage, dict):
        return None, None
    pt, ct = usage.get("prompt_tokens"), usage.get("completion_tokens")
    return (pt if isinstance(pt, int) and pt >= 0 else None), (ct if isinstance(ct, int) and ct >= 0 else None)


def _from_completion(data: dict[str, Any], repairs: Repairs) -> WireCompletion:
    choices = data.get("choices")
    if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
        raise ServerFault("response has no choices")
    message = choices[0].get("message")
    if not isinstance(message, dict):
        raise ServerFault("response choice has no message")
    content = message.get("content")
    if not isinstance(content, str):
        refusal = message.get("refusal")
        if not isinstance(refusal, str):
            raise ServerFault("response message has no text content")
        content = refusal  # the parser sees it and re-asks / falls back
    pt, ct = _usage(data)
    return WireCompletion(content, pt, ct, repairs.notes())


def _from_event_stream(text: str, repairs: Repairs) -> WireCompletion:
    """Join the ``delta.content`` pieces of an unasked server-sent event stream."""
    pieces: list[str] = []
    pt = ct = None
    events = 0
    for line in text.splitlines():
        if not line.startswith("data:"):
            continue
        payload = line[5:].strip()
        if payload == "[DONE]":
            break
        try:
            chunk = json.loads(payload)
        except (ValueError, RecursionError):
            continue  # a broken event: skip it, the rest may still carry the answer
        if not isinstance(chunk, dict):
            continue
        events += 1
        for choice in chunk.get("choices") or []:
            delta = choice.get("delta") if isinstance(choice, dict) else None
            piece = delta.get("content") if isinstance(delta, dict) else None
            if isinstance(piece, str):
                pieces.append(piece)
        cpt, cct = _usage(chunk)
        pt, ct = cpt if cpt is not None else pt, cct if cct is not None else ct
    if not pieces:
        raise ServerFault(f"unasked event stream without content ({events} events)")
    notes = repairs.notes() + [f"unasked event stream: {events} events joined into one answer"]
    return WireCompletion("".join(pieces), pt, ct, notes)
