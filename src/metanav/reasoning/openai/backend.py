"""The OpenAI-compatible backend: GPT-4o (the paper's VLM and LLM), vLLM, Ollama, llama.cpp server.

One chat-completions request per logical call (frontier scoring is ONE batched prompt with the
frontier views attached). Robustness, all bounded and recorded (docs/reasoning.md "Robustness"):

* boundary — every answer is cleaned once on arrival (:mod:`~metanav.reasoning.openai.sanitize`: invalid
  Unicode, control characters, over-long strings and lists), before parsing, memory, prompts, the
  cache or records see it; outgoing messages are made encodable by construction;
* transport — the ``openai`` client runs with ``max_retries=0`` and hands over the raw body, which
  :mod:`~metanav.reasoning.openai.wire` classifies (200 error objects, unasked event streams, cut bodies);
  only server faults are retried (429 honouring ``Retry-After``, 5xx, 408/409, time-outs, dropped
  connections, bodies that are no completion), up to ``max_retries`` times with exponential backoff
  and jitter; other 4xx are not retried; our-side errors fail the call at once;
* breaker and time — :class:`~metanav.reasoning.openai.breaker.CircuitBreaker` fails fast after
  ``breaker_failures`` consecutive failed requests;
  :class:`~metanav.reasoning.openai.time_budget.ModelTimeBudget` caps model wall time per call and
  per episode; :meth:`OpenAIBackend.preflight` checks the endpoint and model before the first episode;
* content — answers are parsed by :mod:`metanav.reasoning.parsing`; an unusable answer is re-asked
  (``max_reasks``) with the parse error, then the kind's documented fallback is returned;
* budget — ``max_calls`` HTTP requests / ``max_tokens`` tokens per backend (= per run); once spent,
  every further call falls back without a request;
* cache — :class:`~metanav.reasoning.cache.ResponseCache` keyed by the endpoint and the full request.

The API key is read from the environment variable named by ``api_key_env`` and is never stored in a
repr, a log line or the cache.
"""

from __future__ import annotations

import json
import logging
import math
import os
import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from email.utils import parsedate_to_datetime
from typing import Any

import numpy as np
import openai

from metanav.reasoning.base import (
    FALLBACK_ANSWER,
    UNIFORM_SCORE,
    AnswerRequest,
    AnswerResult,
    BudgetExhausted,
    CacheMissError,
    CallInfo,
    CallLedger,
    FrontierScores,
    FrontierScoringRequest,
    JudgeRequest,
    JudgeResult,
    ReasoningError,
    ReflectionRequest,
    ReflectionResult,
    SummaryRequest,
    SummaryResult,
    TargetCheck,
    TargetCheckRequest,
)
from metanav.reasoning.cache import ResponseCache, request_key
from metanav.reasoning.config import ReasoningConfig
from metanav.reasoning.openai.breaker import CircuitBreaker
from metanav.reasoning.openai.health import check_endpoint
from metanav.reasoning.openai.images import encode_image
from metanav.reasoning.openai.sanitize import clean_text, clean_value, sendable
from metanav.reasoning.openai.time_budget import ModelTimeBudget
from metanav.reasoning.openai.wire import ServerFault, WireCompletion, read_completion
from metanav.reasoning.parsing import (
    Parsed,
    parse_frontier_scores,
    parse_judge,
    parse_reflection,
    parse_target_check,
    parse_text_field,
)
from metanav.reasoning.rules import rule_summary
from metanav.reasoning.templates import (
    answer_prompt,
    judge_prompt,
    reask_prompt,
    reflection_prompt,
    render,
    scoring_prompt,
    summary_prompt,
    target_prompt,
)
from metanav.types import GoalType, Reflection

log = logging.getLogger(__name__)

MAX_TARGET_VIEWS = 3  # recent keyframes sent with a target check
MAX_ANSWER_VIEWS = 6  # views sent with an EQA answer


class TransportError(ReasoningError):
    """The endpoint gave no usable completion after the bounded retries (or a non-retryable error)."""

    def __init__(self, message: str, requests: int = 0) -> None:
        super().__init__(message)
        self.requests = requests  # HTTP requests spent before giving up (for the ledger)


class LocalRequestError(ReasoningError):
    """Our side could not build or send the request (encoding, validation, a bug): never retried."""


# Errors our own code can raise while building a request or reading an answer. They fail the call
# at once (recorded, then the documented fallback); retrying would only repeat them.
_OUR_SIDE_ERRORS = (UnicodeError, ValueError, TypeError, AttributeError, KeyError, IndexError, OverflowError,
                    RecursionError)


@dataclass
class _Completion:
    text: str
    prompt_tokens: int | None
    completion_tokens: int | None
    cached: bool
    requests: int
    notes: list[str] = field(default_factory=list)  # repairs made at the boundary (cleaning, streams)
    retried: list[str] = field(default_factory=list)  # server faults of the requests before the answer


def _connection_label(exc: openai.APIConnectionError) -> str:
    """What went wrong under a connection error: refused, cut-off body, or another transport fault."""
    cause = exc.__cause__
    text = f"{type(cause).__name__}: {cause}" if cause is not None else str(exc)
    lowered = text.lower()
    if "refused" in lowered:
        return "connection refused"
    if "incomplete" in lowered or "peer closed" in lowered or "remoteprotocol" in lowered:
        return "body cut off mid-way (connection closed early)"
    return f"connection error ({type(cause).__name__ if cause is not None else 'unknown'})"


def _check_encodable(payload: dict[str, Any]) -> None:
    """Serialise the request the way the wire will (UTF-8 JSON); raise LocalRequestError if it cannot."""
    try:
        json.dumps(payload, ensure_ascii=False, allow_nan=False).encode("utf-8")
    except _OUR_SIDE_ERRORS as exc:
        raise LocalRequestError(f"request could not be encoded on our side ({type(exc).__name__}: {exc}); not sent") from None


def endpoint_label(base_url: str | None) -> str:
    """The endpoint as a stable string (the OpenAI API when no base URL is set), no trailing slash."""
    return (base_url or "https://api.openai.com/v1").rstrip("/")


def retry_after_s(headers: Any) -> float | None:
    """Seconds from ``retry-after-ms`` / ``Retry-After`` (seconds or an HTTP date), else None."""
    if headers is None:
        return None
    ms = headers.get("retry-after-ms")
    if ms is not None:
        try:
            value = float(ms) / 1000.0
            return value if math.isfinite(value) and value >= 0 else None
        except ValueError:
            pass
    ra = headers.get("retry-after")
    if ra is None:
        return None
    try:
        value = float(ra)
        return value if math.isfinite(value) and value >= 0 else None
    except ValueError:
        pass
    try:
        when = parsedate_to_datetime(ra)
    except (TypeError, ValueError):
        return None
    return max(0.0, when.timestamp() - time.time())


class OpenAIBackend:
    """:class:`~metanav.reasoning.base.ReasoningBackend` over any OpenAI-compatible endpoint."""

    name = "openai"

    def __init__(
        self,
        config: ReasoningConfig,
        client: Any = None,
        sleep: Callable[[float], None] = time.sleep,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        _validate(config)
        self.config = config
        self.ledger = CallLedger()
        self.base_url = config.base_url or os.environ.get("OPENAI_BASE_URL") or None
        self.endpoint = endpoint_label(self.base_url)
        self._sleep = sleep
        self._clock = clock
        self._rng = random.Random(config.seed)
        self._requests = 0
        self._tokens = 0
        self._json_rejected = False  # set when the endpoint answers HTTP 400 to response_format
        self.breaker = CircuitBreaker(int(config.breaker_failures), float(config.breaker_cooldown_s), clock)
        self._events_seen = 0  # breaker events already copied into the ledger
        self.time_budget = ModelTimeBudget(float(config.call_budget_s), float(config.episode_budget_s), clock)
        self._cache = None if config.cache_mode == "off" else ResponseCache(config.cache_path, config.cache_mode)
        self._client = client
        if client is None:
            key = os.environ.get(config.api_key_env) if config.api_key_env else None
            if not key:
                if self.base_url is None and config.cache_mode != "replay":
                    raise ValueError(
                        f"the openai backend needs an API key in the environment variable "
                        f"{config.api_key_env!r} (or reasoning.base_url / $OPENAI_BASE_URL for a local server)"
                    )
                key = "not-needed"  # local servers (vLLM, Ollama, llama.cpp) accept any key
            self._client = openai.OpenAI(
                api_key=key, base_url=self.base_url, max_retries=0, timeout=float(config.timeout_s)
            )

    def __repr__(self) -> str:
        return f"OpenAIBackend(model={self.config.model!r}, base_url={self.base_url!r}, cache={self._cache!r})"

    @property
    def requests_sent(self) -> int:
        """HTTP requests sent by this backend so far (retries included; cache hits and preflight excluded)."""
        return self._requests

    @property
    def tokens_used(self) -> int:
        return self._tokens

    def close(self) -> None:
        if self._cache is not None:
            self._cache.close()
        close = getattr(self._client, "close", None)
        if callable(close):
            close()

    # --------------------------------------------------------------------------------- preflight

    def preflight(self) -> None:
        """Check, before any episode, that the endpoint answers and knows the configured model(s).

        Lists the endpoint's models; a model missing from the list (llama.cpp lists a file name but
        serves any name) is confirmed with a 1-token request. Raises :class:`ReasoningError` with one
        line naming the endpoint and the fix. Skipped in replay mode (no request is ever sent).
        """
        if self._cache is not None and self._cache.mode == "replay":
            return
        check_endpoint(self._client, self.endpoint, self._models_to_check(), float(self.config.preflight_timeout_s))

    def _models_to_check(self) -> list[str]:
        return list(dict.fromkeys(m for m in (self.config.model, self.config.llm_model) if m))

    # ---------------------------------------------------------------------------------- transport

    def _check_budget(self) -> None:
        c = self.config
        if c.max_calls and self._requests >= c.max_calls:
            raise BudgetExhausted(f"call budget of {c.max_calls} requests exhausted")
        if c.max_tokens and self._tokens >= c.max_tokens:
            raise BudgetExhausted(f"token budget of {c.max_tokens} tokens exhausted")

    def _backoff(self, attempt: int, hint: float | None) -> float:
        c = self.config
        if hint is not None:
            return min(c.backoff_max_s, hint)
        return min(c.backoff_max_s, c.backoff_base_s * (2.0**attempt)) * self._rng.uniform(0.5, 1.0)

    def _params(self, model: str, json_mode: bool) -> dict[str, Any]:
        params: dict[str, Any] = {
            "model": model,
            "temperature": float(self.config.temperature),
            "max_tokens": int(self.config.max_completion_tokens),
        }
        if json_mode and self.config.json_mode and not self._json_rejected:
            params["response_format"] = {"type": "json_object"}
        return params

    def _send(self, params: dict[str, Any], messages: list[dict[str, Any]], timeout: float) -> WireCompletion:
        """One HTTP request; the raw body is classified by
        :func:`~metanav.reasoning.openai.wire.read_completion`."""
        raw = self._client.chat.completions.with_raw_response.create(messages=messages, timeout=timeout, **params)
        return read_completion(str(raw.headers.get("content-type", "")), raw.http_response.content)

    def _request(self, kind: str, params: dict[str, Any], messages: list[dict[str, Any]], deadline: float) -> _Completion:
        """One completion with bounded retries; raises TransportError / BudgetExhausted / LocalRequestError.

        Only what the server did is retried (429, 5xx, 408/409, time-outs, dropped connections, bodies
        that are not a completion); every failed request feeds the circuit breaker, and no retry
        starts after ``deadline`` (the call's share of the model-time budget).
        """
        c = self.config
        _check_encodable({"messages": messages, **params})
        sent = 0
        last = "no request sent"
        faults: list[str] = []
        for attempt in range(int(c.max_retries) + 1):
            self._check_budget()
            if not self.breaker.allow():
                raise TransportError(
                    f"{kind}: circuit open ({self.endpoint} failed {self.breaker.threshold} requests in a row, "
                    f"last: {self.breaker.last_reason}); not sent, failing fast for "
                    f"{self.breaker.seconds_left():.0f} s more", sent)
            left = deadline - self._clock()
            if left <= 0:
                raise TransportError(f"{kind}: call time budget spent after {sent} requests (last: {last})", sent)
            self._requests += 1
            sent += 1
            hint: float | None = None
            try:
                wire = self._send(params, messages, min(float(c.timeout_s), left))
                self.breaker.success()
                self._tokens += int(wire.prompt_tokens or 0) + int(wire.completion_tokens or 0)
                retried = [f"retried after: {f}" for f in faults]
                return _Completion(wire.text, wire.prompt_tokens, wire.completion_tokens, False, sent, list(wire.notes), retried)
            except openai.RateLimitError as exc:
                self.breaker.success()  # the server is alive, only busy: Retry-After says when
                hint = retry_after_s(getattr(exc.response, "headers", None))
                last = "HTTP 429 rate limited"
            except openai.APIStatusError as exc:
                last = f"HTTP {exc.status_code}"
                if exc.status_code == 400 and "response_format" in params:
                    # some servers (older vLLM / llama.cpp builds) reject JSON mode: ask without it from
                    # now on; the prompt still asks for JSON and the parser copes with prose around it
                    log.warning("%s: endpoint rejected response_format (HTTP 400); continuing without JSON mode", kind)
                    self.breaker.success()
                    self._json_rejected = True
                    params = {k: v for k, v in params.items() if k != "response_format"}
                    continue
                if exc.status_code < 500 and exc.status_code not in (408, 409):
                    self.breaker.success()
                    raise TransportError(f"{kind}: endpoint refused the request ({last})", sent) from None
                hint = retry_after_s(getattr(exc.response, "headers", None))
                self.breaker.failure(last)
            except openai.APITimeoutError:
                last = f"timeout after {min(float(c.timeout_s), left):g} s"
                self.breaker.failure(last)
            except openai.APIConnectionError as exc:
                last = _connection_label(exc)
                self.breaker.failure(last)
            except ServerFault as fault:
                last = fault.reason
                if not fault.retry:
                    self.breaker.success()
                    raise TransportError(f"{kind}: endpoint refused the request ({last})", sent) from None
                self.breaker.failure(last)
            faults.append(last)
            if self.breaker.is_open:
                raise TransportError(f"{kind}: circuit opened after repeated failures of {self.endpoint} "
                                     f"(last: {last}); later calls fail fast", sent)
            if attempt < c.max_retries:
                delay = self._backoff(attempt, hint)
                if self._clock() + delay >= deadline:
                    raise TransportError(f"{kind}: call time budget spent after {sent} requests (last: {last})", sent)
                log.warning("%s request failed (%s); retry %d/%d in %.2f s", kind, last, attempt + 1, c.max_retries, delay)
                self._sleep(delay)
        raise TransportError(f"{kind}: no completion after {sent} requests (last: {last})", sent)

    def _complete(
        self, kind: str, model: str, messages: list[dict[str, Any]], json_mode: bool, deadline: float
    ) -> _Completion:
        params = self._params(model, json_mode)
        outgoing = sendable(messages)
        key = ""
        if self._cache is not None:
            key = request_key({"endpoint": self.endpoint, "params": params, "messages": outgoing})
        comp: _Completion | None = None
        if self._cache is not None and self._cache.reads:
            hit = self._cache.get(key)
            if hit is not None:
                comp = _Completion(str(hit["text"]), hit.get("prompt_tokens"), hit.get("completion_tokens"), True, 0)
            elif self._cache.mode == "replay":
                raise CacheMissError(
                    f"replay mode: no recorded answer for this {kind} request (key {key[:16]}) in "
                    f"{self._cache.path}; the run differs from the recording (config, seed or code changed). "
                    f"Use reasoning.cache_mode=read-write to fill the gaps."
                )
        if comp is None:
            comp = self._request(kind, params, outgoing, deadline)
        # the boundary: nothing below (parser, memory, prompts, cache, records) sees uncleaned text
        comp.text, repairs = clean_text(comp.text, int(self.config.max_answer_chars))
        comp.notes += repairs.notes()
        if self._cache is not None and not comp.cached:
            self._cache.put(
                key,
                kind,
                model,
                {"text": comp.text, "prompt_tokens": comp.prompt_tokens, "completion_tokens": comp.completion_tokens},
            )
        return comp

    # ------------------------------------------------------------------------------- call engine

    def _call(
        self,
        kind: str,
        model: str,
        messages: list[dict[str, Any]],
        parse: Callable[[str], Parsed[Any]],
        build: Callable[[Any, CallInfo], Any],
        fallback: Callable[[CallInfo], Any],
        json_mode: bool = True,
        episode: str | None = None,
    ) -> Any:
        """One logical call: ask, parse, re-ask on an unusable answer, else the documented fallback.

        ``episode`` (the instruction's episode id; None for evaluation-side calls) is charged the
        call's wall time against ``reasoning.episode_budget_s``.
        """
        t0 = time.perf_counter()
        started = self._clock()
        info = CallInfo(attempts=0)
        try:
            deadline = self.time_budget.deadline(episode)
            return self._ask(kind, model, messages, parse, build, fallback, json_mode, deadline, t0, info)
        except BudgetExhausted as exc:
            info.status, info.error = "fallback", str(exc)
            log.warning("%s call fell back: %s", kind, info.error)
            return self._finish(kind, t0, info, None, None, False, fallback)
        finally:
            self.time_budget.spend(episode, self._clock() - started)

    def _ask(
        self,
        kind: str,
        model: str,
        messages: list[dict[str, Any]],
        parse: Callable[[str], Parsed[Any]],
        build: Callable[[Any, CallInfo], Any],
        fallback: Callable[[CallInfo], Any],
        json_mode: bool,
        deadline: float,
        t0: float,
        info: CallInfo,
    ) -> Any:
        conversation = list(messages)
        problems: list[str] = []
        all_cached = True
        pt = ct = None
        c = self.config
        for ask in range(int(c.max_reasks) + 1):
            if ask > 0 and self._clock() >= deadline:
                problems.append(f"{kind}: call time budget spent before re-ask {ask}")
                break
            try:
                comp = self._complete(kind, model, conversation, json_mode, deadline)
                parsed = parse(comp.text)
                value = None
                if parsed.ok:
                    value, repairs = clean_value(parsed.value, int(c.max_field_chars), int(c.max_list_items))
                    parsed.notes += repairs.notes()
                    if repairs:
                        parsed.status = "repaired"
            except (TransportError, BudgetExhausted) as exc:
                problems.append(str(exc))
                info.api_requests += int(getattr(exc, "requests", 0))
                all_cached = False
                break
            except LocalRequestError as exc:
                problems.append(f"{kind}: {exc}")
                all_cached = False
                break
            except _OUR_SIDE_ERRORS as exc:
                # our bug, not the server's: fail this call now (recorded), never retry it
                log.exception("%s call failed on our side", kind)
                problems.append(f"{kind}: our-side error, not retried ({type(exc).__name__}: {exc})")
                all_cached = False
                break
            info.attempts += 1
            info.api_requests += comp.requests
            all_cached = all_cached and comp.cached
            if comp.prompt_tokens is not None:
                pt = (pt or 0) + comp.prompt_tokens
            if comp.completion_tokens is not None:
                ct = (ct or 0) + comp.completion_tokens
            info.raw_text = comp.text
            if parsed.ok:
                clean = ask == 0 and parsed.status == "parsed" and not comp.notes
                info.status = "parsed" if clean else "repaired"
                info.error = "; ".join(problems + comp.retried + comp.notes + parsed.notes)
                return self._finish(kind, t0, info, pt, ct, all_cached, lambda i, v=value: build(v, i))
            problems += comp.retried + comp.notes + [parsed.error]
            conversation = conversation + [
                {"role": "assistant", "content": comp.text},
                {"role": "user", "content": reask_prompt(parsed.error)},
            ]
        info.status = "fallback"
        info.error = "; ".join(problems)
        log.warning("%s call fell back: %s", kind, info.error)
        return self._finish(kind, t0, info, pt, ct, all_cached, fallback)

    def _finish(self, kind: str, t0: float, info: CallInfo, pt: Any, ct: Any, cached: bool, make: Callable) -> Any:
        info.latency_ms = (time.perf_counter() - t0) * 1000.0
        info.prompt_tokens, info.completion_tokens = pt, ct
        info.cached = cached and info.attempts > 0
        result = make(info)
        self.ledger.record(kind, result)
        fresh = self.breaker.events[self._events_seen:]
        for event in fresh:
            self.ledger.note_event(event)
        self._events_seen += len(fresh)
        return result

    # ---------------------------------------------------------------------------------- messages

    def _image(self, image: np.ndarray) -> dict[str, Any]:
        c = self.config
        return {"type": "image_url", "image_url": {"url": encode_image(image, c.image_size, c.image_format, c.jpeg_quality)}}

    def _system(self) -> dict[str, Any]:
        return {"role": "system", "content": render("system.txt")}

    def _goal_image_parts(self, instruction: Any) -> list[dict[str, Any]]:
        if instruction.goal_type is GoalType.IMAGE and instruction.image is not None:
            return [{"type": "text", "text": "Goal image:"}, self._image(instruction.image)]
        return []

    @property
    def _llm(self) -> str:
        return self.config.llm_model or self.config.model

    # ------------------------------------------------------------------------------------- calls

    def score_frontiers(self, request: FrontierScoringRequest) -> FrontierScores:
        ids = request.frontier_ids
        with_views = [f for f in sorted(request.frontiers, key=lambda f: f.region_id) if f.view is not None]
        with_views = with_views[: max(0, int(self.config.max_frontier_images))]
        prompt = scoring_prompt(request, self.config.context_radius_m, {int(f.region_id) for f in with_views})
        parts: list[dict[str, Any]] = [{"type": "text", "text": prompt}, *self._goal_image_parts(request.instruction)]
        for f in with_views:
            parts += [{"type": "text", "text": f"Frontier {f.region_id} view:"}, self._image(f.view)]
        messages = [self._system(), {"role": "user", "content": parts}]

        def build(v: Any, info: CallInfo) -> FrontierScores:
            return FrontierScores(scores=v.scores, reasons=v.reasons, rationale=v.rationale, **vars(info))

        def fallback(info: CallInfo) -> FrontierScores:
            return FrontierScores(scores={i: UNIFORM_SCORE for i in ids}, **vars(info))

        if not ids:
            return self._finish("navigation", time.perf_counter(), CallInfo(attempts=0), None, None, False,
                                lambda i: FrontierScores(scores={}, **vars(i)))
        return self._call("navigation", self.config.model, messages, lambda t: parse_frontier_scores(t, ids), build,
                          fallback, episode=_episode(request.instruction))

    def check_target(self, request: TargetCheckRequest) -> TargetCheck:
        views = request.recent_views[-MAX_TARGET_VIEWS:]
        parts: list[dict[str, Any]] = [{"type": "text", "text": target_prompt(request, len(views))}]
        parts += self._goal_image_parts(request.instruction)
        parts += [self._image(v) for v in views]
        messages = [self._system(), {"role": "user", "content": parts}]
        ids = [o.object_id for o in request.objects]

        def build(v: Any, info: CallInfo) -> TargetCheck:
            return TargetCheck(found=v.found, object_id=v.object_id, confidence=v.confidence, reason=v.reason, **vars(info))

        def fallback(info: CallInfo) -> TargetCheck:
            return TargetCheck(found=False, **vars(info))

        return self._call("target_check", self.config.model, messages, lambda t: parse_target_check(t, ids), build,
                          fallback, episode=_episode(request.instruction))

    def reflect(self, request: ReflectionRequest) -> ReflectionResult:
        prompt = reflection_prompt(request, self.config.reflection_visit_radius_m)
        messages = [self._system(), {"role": "user", "content": prompt}]
        fids = [int(f.region_id) for f in request.frontiers]

        def build(v: Any, info: CallInfo) -> ReflectionResult:
            refl = Reflection(v.avoid, v.try_next, v.evidence, v.avoid_regions, v.try_frontier_ids, step=request.step)
            return ReflectionResult(reflection=refl, **vars(info))

        def fallback(info: CallInfo) -> ReflectionResult:
            return ReflectionResult(reflection=Reflection([], [], "", step=request.step), **vars(info))

        return self._call("reflection", self._llm, messages, lambda t: parse_reflection(t, fids), build, fallback,
                          episode=_episode(request.instruction))

    def summarize(self, request: SummaryRequest) -> SummaryResult:
        messages = [self._system(), {"role": "user", "content": summary_prompt(request)}]

        def build(v: Any, info: CallInfo) -> SummaryResult:
            return SummaryResult(text=v, **vars(info))

        def fallback(info: CallInfo) -> SummaryResult:
            return SummaryResult(text=rule_summary(request), **vars(info))

        return self._call("summary", self._llm, messages, lambda t: parse_text_field(t, "summary", "text"), build,
                          fallback, episode=_episode(request.instruction))

    def answer(self, request: AnswerRequest) -> AnswerResult:
        views = request.views[:MAX_ANSWER_VIEWS]
        parts: list[dict[str, Any]] = [{"type": "text", "text": answer_prompt(request, len(views))}]
        parts += [self._image(v) for v in views]
        messages = [self._system(), {"role": "user", "content": parts}]

        def build(v: Any, info: CallInfo) -> AnswerResult:
            return AnswerResult(text=v, **vars(info))

        def fallback(info: CallInfo) -> AnswerResult:
            return AnswerResult(text=FALLBACK_ANSWER, **vars(info))

        return self._call(
            "answer", self.config.model, messages, lambda t: parse_text_field(t, "answer", "text", max_chars=500), build,
            fallback, episode=_episode(request.instruction),
        )

    def judge(self, request: JudgeRequest) -> JudgeResult:
        if not request.candidate_answer or not request.candidate_answer.strip():
            # OpenEQA: a missing answer scores 1 without asking the judge
            return self._finish("judge", time.perf_counter(), CallInfo(attempts=0, error="no answer"), None, None,
                                False, lambda i: JudgeResult(score=1, **vars(i)))
        messages = [{"role": "user", "content": judge_prompt(request)}]
        return self._call(
            "judge",
            self._llm,
            messages,
            parse_judge,
            lambda v, info: JudgeResult(score=v, **vars(info)),
            lambda info: JudgeResult(score=1, **vars(info)),
            json_mode=False,  # the judge answers "Your mark: n", OpenEQA's format
        )


def _episode(instruction: Any) -> str | None:
    """The episode a call is charged to (``reasoning.episode_budget_s``); None when it has no id."""
    return str(instruction.episode_id) or None


def _validate(c: ReasoningConfig) -> None:
    if c.cache_mode not in ("off", "read-write", "record", "replay"):
        raise ValueError(f"reasoning.cache_mode must be off|read-write|record|replay, got {c.cache_mode!r}")
    if c.image_size <= 0:
        raise ValueError(f"reasoning.image_size must be positive, got {c.image_size}")
    if c.timeout_s <= 0:
        raise ValueError(f"reasoning.timeout_s must be positive, got {c.timeout_s}")
    for name in ("max_retries", "max_reasks", "max_calls", "max_tokens", "max_completion_tokens", "breaker_failures"):
        if int(getattr(c, name)) < 0:
            raise ValueError(f"reasoning.{name} must be >= 0, got {getattr(c, name)}")
    if c.backoff_base_s < 0 or c.backoff_max_s < 0:
        raise ValueError("reasoning.backoff_base_s and backoff_max_s must be >= 0")
    for name in ("max_answer_chars", "max_field_chars", "max_list_items"):
        if int(getattr(c, name)) <= 0:
            raise ValueError(f"reasoning.{name} must be positive, got {getattr(c, name)}")
    for name in ("breaker_cooldown_s", "call_budget_s", "episode_budget_s"):
        if not float(getattr(c, name)) >= 0:
            raise ValueError(f"reasoning.{name} must be >= 0 s (0 = no cap), got {getattr(c, name)}")
    if not c.preflight_timeout_s > 0:
        raise ValueError(f"reasoning.preflight_timeout_s must be positive, got {c.preflight_timeout_s}")
    if not c.model:
        raise ValueError("reasoning.model must name a model")
