"""Is the model endpoint usable? The preflight before the first episode.

* :func:`check_endpoint` — before the first episode: the endpoint answers and serves the configured
  model(s); otherwise one line naming the endpoint and the fix (``--allow-offline-fallback``).
* :func:`run_preflight` — the harness's entry: a backend with a ``preflight()`` is checked; with
  ``reasoning.allow_offline_fallback`` a failure becomes a warning and the run goes on on fallbacks.

Whether a finished run really used the model is the summary's job
(:func:`metanav.evaluation.summary.fallback_warning`); it lives there so that reading results never
imports the ``openai`` client (about 1 s).
"""

from __future__ import annotations

import logging
from typing import Any

import openai

from metanav.reasoning.base import ReasoningError

log = logging.getLogger(__name__)

_FIX = ("start the server, fix reasoning.base_url / $OPENAI_BASE_URL / reasoning.model, "
        "or pass --allow-offline-fallback (reasoning.allow_offline_fallback=true) to run on fallbacks")


def _why(exc: openai.APIConnectionError) -> str:
    """"connection refused" or the transport error's class name (never the request, never the key)."""
    cause = exc.__cause__
    if cause is not None and "refused" in str(cause).lower():
        return "connection refused"
    return type(cause).__name__ if cause is not None else "connection error"


def _listed_models(client: Any, endpoint: str, timeout_s: float) -> set[str] | None:
    """The ids the endpoint lists under /models; None when it has no such listing."""
    try:
        page = client.models.with_raw_response.list(timeout=timeout_s)
        data = page.parse()
    except openai.APITimeoutError:
        raise ReasoningError(f"model endpoint {endpoint} did not answer within {timeout_s:g} s; {_FIX}") from None
    except openai.APIConnectionError as exc:
        raise ReasoningError(f"model endpoint {endpoint} cannot be reached ({_why(exc)}); {_FIX}") from None
    except (openai.AuthenticationError, openai.PermissionDeniedError) as exc:
        raise ReasoningError(f"model endpoint {endpoint} refused the API key (HTTP {exc.status_code}); "
                             "set the variable named by reasoning.api_key_env") from None
    except openai.APIStatusError:
        return None  # no /models listing here (some proxies): the 1-token request decides
    except (ValueError, TypeError, AttributeError):
        return None  # a listing we cannot read: the 1-token request decides
    ids = {str(getattr(m, "id", "")) for m in getattr(data, "data", None) or []}
    return ids or None


def _tiny_request(client: Any, endpoint: str, model: str, timeout_s: float) -> None:
    """A 1-token completion: the endpoint's own word on whether it serves ``model``."""
    try:
        client.chat.completions.with_raw_response.create(
            model=model, messages=[{"role": "user", "content": "Reply with OK."}], max_tokens=1, timeout=timeout_s
        )
    except openai.APITimeoutError:
        raise ReasoningError(f"model endpoint {endpoint} did not answer within {timeout_s:g} s; {_FIX}") from None
    except openai.APIConnectionError as exc:
        raise ReasoningError(f"model endpoint {endpoint} cannot be reached ({_why(exc)}); {_FIX}") from None
    except openai.APIStatusError as exc:
        if exc.status_code in (400, 404, 422):
            raise ReasoningError(f"model {model!r} is unknown at {endpoint} (HTTP {exc.status_code}); {_FIX}") from None
        if exc.status_code in (401, 403):
            raise ReasoningError(f"model endpoint {endpoint} refused the API key (HTTP {exc.status_code}); "
                                 "set the variable named by reasoning.api_key_env") from None
        # 429 / 5xx: the server is there and knows the request; the run's retries and breaker handle load


def check_endpoint(client: Any, endpoint: str, models: list[str], timeout_s: float) -> None:
    """Raise :class:`ReasoningError` (one line) unless ``endpoint`` answers and serves every model."""
    listed = _listed_models(client, endpoint, timeout_s)
    for model in models:
        if listed is not None and model in listed:
            continue
        _tiny_request(client, endpoint, model, timeout_s)


def run_preflight(backend: Any, allow_offline_fallback: bool) -> str | None:
    """Check ``backend`` before the first episode (if it has a ``preflight``).

    Returns None when it passed (or has nothing to check); the warning line when it failed and
    ``allow_offline_fallback`` is set; raises :class:`ReasoningError` when it failed otherwise.
    """
    check = getattr(backend, "preflight", None)
    if not callable(check):
        return None
    try:
        check()
    except ReasoningError as exc:
        if not allow_offline_fallback:
            raise
        warning = f"{exc} — going on anyway (reasoning.allow_offline_fallback=true): calls will fall back"
        log.warning("%s", warning)
        return warning
    return None
