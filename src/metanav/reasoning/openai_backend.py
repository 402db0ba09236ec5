"""The OpenAI-compatible backend: GPT-4o (the paper's VLM and LLM), vLLM, Ollama, llama.cpp server.

One chat-completions request per logical call (frontier scoring is ONE batched prompt with the
frontier views attached). Robustness, all bounded and recorded:

* transport — the ``openai`` client runs with ``max_retries=0``; this module retries 429 (honouring
  ``Retry-After``), 5xx, 408/409, timeouts, dropped connections and unparseable bodies up to
  ``max_retries`` times with exponential backoff and jitter; other 4xx (bad key, unknown model) are
  not retried;
* content — answers are parsed by :mod:`metanav.reasoning.parsing`; an unusable answer is re-asked
  (``max_reasks``) with the parse error, then the kind's documented fallback is returned;
* budget — ``max_calls`` HTTP requests / ``max_tokens`` tokens per backend (= per run); once spent,
  every further call falls back without a request;
* cache — :class:`~metanav.reasoning.cache.ResponseCache` keyed by the full request.

The API key is read from the environment variable named by ``api_key_env`` and is never stored in a
repr, a log line or the cache.
"""

from __future__ import annotations

import logging
import math
import os
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from email.utils import parsedate_to_datetime
from typing import Any

import numpy as np
import openai

from metanav.reasoning import templates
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
from metanav.reasoning.images import encode_image
from metanav.reasoning.parsing import (
    Parsed,
    parse_frontier_scores,
    parse_judge,
    parse_reflection,
    parse_target_check,
    parse_text_field,
)
from metanav.reasoning.rules import rule_summary
from metanav.types import GoalType, Reflection

log = logging.getLogger(__name__)

MAX_TARGET_VIEWS = 3  # recent keyframes sent with a target check
MAX_ANSWER_VIEWS = 6  # views sent with an EQA answer


class TransportError(ReasoningError):
    """The endpoint gave no usable completion after the bounded retries (or a non-retryable error)."""

    def __init__(self, message: str, requests: int = 0) -> None:
        super().__init__(message)
        self.requests = requests  # HTTP requests spent before giving up (for the ledger)


@dataclass
class _Completion:
    text: str
    prompt_tokens: int | None
    completion_tokens: int | None
    cached: bool
    requests: int


class _BadBody(ValueError):
    """A 200 response that is not a chat completion (garbage, no choices, no message)."""


def _extract(resp: Any) -> tuple[str, int | None, int | None]:
    choices = getattr(resp, "choices", None)
    if not choices:
        raise _BadBody(f"response has no choices ({type(resp).__name__})")
    message = getattr(choices[0], "message", None)
    content = getattr(message, "content", None)
    if not isinstance(content, str):
        refusal = getattr(message, "refusal", None)
        if isinstance(refusal, str):
            content = refusal  # the parser sees it and re-asks / falls back
        else:
            raise _BadBody("response message has no text content")
    usage = getattr(resp, "usage", None)
    pt = getattr(usage, "prompt_tokens", None)
    ct = getattr(usage, "completion_tokens", None)
    return content, (int(pt) if isinstance(pt, int) else None), (int(ct) if isinstance(ct, int) else None)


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
    ) -> None:
        _validate(config)
        self.config = config
        self.ledger = CallLedger()
        self.base_url = config.base_url or os.environ.get("OPENAI_BASE_URL") or None
        self._sleep = sleep
        self._rng = random.Random(config.seed)
        self._requests = 0
        self._tokens = 0
        self._json_rejected = False  # set when the endpoint answers HTTP 400 to response_format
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
        """HTTP requests sent by this backend so far (retries included; cache hits excluded)."""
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

    def _request(self, kind: str, params: dict[str, Any], messages: list[dict[str, Any]]) -> _Completion:
        """One completion with bounded retries; raises TransportError / BudgetExhausted."""
        c = self.config
        sent = 0
        last = ""
        for attempt in range(int(c.max_retries) + 1):
            self._check_budget()
            self._requests += 1
            sent += 1
            hint: float | None = None
            try:
                resp = self._client.chat.completions.create(messages=messages, timeout=float(c.timeout_s), **params)
                text, pt, ct = _extract(resp)
                self._tokens += int(pt or 0) + int(ct or 0)
                return _Completion(text, pt, ct, False, sent)
            except openai.RateLimitError as exc:
                hint = retry_after_s(getattr(exc.response, "headers", None))
                last = "HTTP 429 rate limited"
            except openai.APIStatusError as exc:
                last = f"HTTP {exc.status_code}"
                if exc.status_code == 400 and "response_format" in params:
                    # some servers (older vLLM / llama.cpp builds) reject JSON mode: ask without it from
                    # now on; the prompt still asks for JSON and the parser copes with prose around it
                    log.warning("%s: endpoint rejected response_format (HTTP 400); continuing without JSON mode", kind)
                    self._json_rejected = True
                    params = {k: v for k, v in params.items() if k != "response_format"}
                    continue
                if exc.status_code < 500 and exc.status_code not in (408, 409):
                    raise TransportError(f"{kind}: endpoint refused the request ({last})", sent) from None
                hint = retry_after_s(getattr(exc.response, "headers", None))
            except openai.APITimeoutError:
                last = f"timeout after {c.timeout_s:g} s"
            except openai.APIConnectionError:
                last = "connection error"
            except (_BadBody, ValueError, TypeError, AttributeError) as exc:
                last = f"malformed response body ({type(exc).__name__})"
            if attempt < c.max_retries:
                delay = self._backoff(attempt, hint)
                log.warning("%s request failed (%s); retry %d/%d in %.2f s", kind, last, attempt + 1, c.max_retries, delay)
                self._sleep(delay)
        raise TransportError(f"{kind}: no completion after {sent} requests (last: {last})", sent)

    def _complete(self, kind: str, model: str, messages: list[dict[str, Any]], json_mode: bool) -> _Completion:
        params = self._params(model, json_mode)
        key = request_key({"params": params, "messages": messages}) if self._cache is not None else ""
        if self._cache is not None and self._cache.reads:
            hit = self._cache.get(key)
            if hit is not None:
                return _Completion(str(hit["text"]), hit.get("prompt_tokens"), hit.get("completion_tokens"), True, 0)
            if self._cache.mode == "replay":
                raise CacheMissError(
                    f"replay mode: no recorded answer for this {kind} request (key {key[:16]}) in "
                    f"{self._cache.path}; the run differs from the recording (config, seed or code changed). "
                    f"Use reasoning.cache_mode=read-write to fill the gaps."
                )
        comp = self._request(kind, params, messages)
        if self._cache is not None:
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
    ) -> Any:
        t0 = time.perf_counter()
        info = CallInfo(attempts=0)
        conversation = list(messages)
        problems: list[str] = []
        all_cached = True
        pt = ct = None
        for ask in range(int(self.config.max_reasks) + 1):
            try:
                comp = self._complete(kind, model, conversation, json_mode)
            except (TransportError, BudgetExhausted) as exc:
                problems.append(str(exc))
                info.api_requests += int(getattr(exc, "requests", 0))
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
            parsed = parse(comp.text)
            if parsed.ok:
                info.status = "parsed" if ask == 0 and parsed.status == "parsed" else "repaired"
                info.error = "; ".join(problems + parsed.notes)
                value = parsed.value
                return self._finish(kind, t0, info, pt, ct, all_cached, lambda i, v=value: build(v, i))
            problems.append(parsed.error)
            conversation = conversation + [
                {"role": "assistant", "content": comp.text},
                {"role": "user", "content": templates.reask_prompt(parsed.error)},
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
        return result

    # ---------------------------------------------------------------------------------- messages

    def _image(self, image: np.ndarray) -> dict[str, Any]:
        c = self.config
        return {"type": "image_url", "image_url": {"url": encode_image(image, c.image_size, c.image_format, c.jpeg_quality)}}

    def _system(self) -> dict[str, Any]:
        return {"role": "system", "content": templates.render("system.txt")}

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
        prompt = templates.scoring_prompt(request, self.config.context_radius_m, {int(f.region_id) for f in with_views})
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
        return self._call("navigation", self.config.model, messages, lambda t: parse_frontier_scores(t, ids), build, fallback)

    def check_target(self, request: TargetCheckRequest) -> TargetCheck:
        views = request.recent_views[-MAX_TARGET_VIEWS:]
        parts: list[dict[str, Any]] = [{"type": "text", "text": templates.target_prompt(request, len(views))}]
        parts += self._goal_image_parts(request.instruction)
        parts += [self._image(v) for v in views]
        messages = [self._system(), {"role": "user", "content": parts}]
        ids = [o.object_id for o in request.objects]

        def build(v: Any, info: CallInfo) -> TargetCheck:
            return TargetCheck(found=v.found, object_id=v.object_id, confidence=v.confidence, reason=v.reason, **vars(info))

        def fallback(info: CallInfo) -> TargetCheck:
            return TargetCheck(found=False, **vars(info))

        return self._call("target_check", self.config.model, messages, lambda t: parse_target_check(t, ids), build, fallback)

    def reflect(self, request: ReflectionRequest) -> ReflectionResult:
        prompt = templates.reflection_prompt(request, self.config.reflection_visit_radius_m)
        messages = [self._system(), {"role": "user", "content": prompt}]
        fids = [int(f.region_id) for f in request.frontiers]

        def build(v: Any, info: CallInfo) -> ReflectionResult:
            refl = Reflection(v.avoid, v.try_next, v.evidence, v.avoid_regions, v.try_frontier_ids, step=request.step)
            return ReflectionResult(reflection=refl, **vars(info))

        def fallback(info: CallInfo) -> ReflectionResult:
            return ReflectionResult(reflection=Reflection([], [], "", step=request.step), **vars(info))

        return self._call("reflection", self._llm, messages, lambda t: parse_reflection(t, fids), build, fallback)

    def summarize(self, request: SummaryRequest) -> SummaryResult:
        messages = [self._system(), {"role": "user", "content": templates.summary_prompt(request)}]

        def build(v: Any, info: CallInfo) -> SummaryResult:
            return SummaryResult(text=v, **vars(info))

        def fallback(info: CallInfo) -> SummaryResult:
            return SummaryResult(text=rule_summary(request), **vars(info))

        return self._call("summary", self._llm, messages, lambda t: parse_text_field(t, "summary", "text"), build, fallback)

    def answer(self, request: AnswerRequest) -> AnswerResult:
        views = request.views[:MAX_ANSWER_VIEWS]
        parts: list[dict[str, Any]] = [{"type": "text", "text": templates.answer_prompt(request, len(views))}]
        parts += [self._image(v) for v in views]
        messages = [self._system(), {"role": "user", "content": parts}]

        def build(v: Any, info: CallInfo) -> AnswerResult:
            return AnswerResult(text=v, **vars(info))

        def fallback(info: CallInfo) -> AnswerResult:
            return AnswerResult(text=FALLBACK_ANSWER, **vars(info))

        return self._call(
            "answer", self.config.model, messages, lambda t: parse_text_field(t, "answer", "text", max_chars=500), build, fallback
        )

    def judge(self, request: JudgeRequest) -> JudgeResult:
        if not request.candidate_answer or not request.candidate_answer.strip():
            # OpenEQA: a missing answer scores 1 without asking the judge
            return self._finish("judge", time.perf_counter(), CallInfo(attempts=0, error="no answer"), None, None,
                                False, lambda i: JudgeResult(score=1, **vars(i)))
        messages = [{"role": "user", "content": templates.judge_prompt(request)}]
        return self._call(
            "judge",
            self._llm,
            messages,
            parse_judge,
            lambda v, info: JudgeResult(score=v, **vars(info)),
            lambda info: JudgeResult(score=1, **vars(info)),
            json_mode=False,  # the judge answers "Your mark: n", OpenEQA's format
        )


def _validate(c: ReasoningConfig) -> None:
    if c.cache_mode not in ("off", "read-write", "record", "replay"):
        raise ValueError(f"reasoning.cache_mode must be off|read-write|record|replay, got {c.cache_mode!r}")
    if c.image_size <= 0:
        raise ValueError(f"reasoning.image_size must be positive, got {c.image_size}")
    if c.timeout_s <= 0:
        raise ValueError(f"reasoning.timeout_s must be positive, got {c.timeout_s}")
    for name in ("max_retries", "max_reasks", "max_calls", "max_tokens", "max_completion_tokens"):
        if int(getattr(c, name)) < 0:
            raise ValueError(f"reasoning.{name} must be >= 0, got {getattr(c, name)}")
    if c.backoff_base_s < 0 or c.backoff_max_s < 0:
        raise ValueError("reasoning.backoff_base_s and backoff_max_s must be >= 0")
    if not c.model:
        raise ValueError("reasoning.model must name a model")
