"""metanav.reasoning — the foundation-model calls of MetaNav behind one interface.

``build_backend(config)`` returns a :class:`~metanav.reasoning.base.ReasoningBackend`:
``"offline"`` (MiniLM text embeddings + explicit rules; no key, no network) or ``"openai"`` (any
OpenAI-compatible chat-completions endpoint: GPT-4o, vLLM, Ollama, llama.cpp server).
"""

from __future__ import annotations

from collections.abc import Callable

from metanav.reasoning.base import (
    CALL_KINDS,
    AnswerRequest,
    AnswerResult,
    CallLedger,
    FrontierScores,
    FrontierScoringRequest,
    JudgeRequest,
    JudgeResult,
    LedgerSnapshot,
    ReasoningBackend,
    ReflectionRequest,
    ReflectionResult,
    SummaryRequest,
    SummaryResult,
    TargetCheck,
    TargetCheckRequest,
)
from metanav.reasoning.config import ReasoningConfig

BackendFactory = Callable[[ReasoningConfig], ReasoningBackend]
_REGISTRY: dict[str, BackendFactory] = {}


def register_backend(name: str, factory: BackendFactory) -> None:
    """Add a backend under ``name`` (``ReasoningConfig.backend``)."""
    _REGISTRY[name] = factory


def _offline(config: ReasoningConfig) -> ReasoningBackend:
    from metanav.reasoning.offline.backend import OfflineBackend

    return OfflineBackend(config)


def _openai(config: ReasoningConfig) -> ReasoningBackend:
    from metanav.reasoning.openai.backend import OpenAIBackend

    return OpenAIBackend(config)


register_backend("offline", _offline)
register_backend("openai", _openai)


def available_backends() -> list[str]:
    return sorted(_REGISTRY)


def build_backend(config: ReasoningConfig) -> ReasoningBackend:
    """The backend ``config.backend`` names; an unknown name is a ``ValueError`` listing the choices."""
    if not isinstance(config, ReasoningConfig):
        raise TypeError(f"build_backend needs a ReasoningConfig, got {type(config).__name__}")
    try:
        factory = _REGISTRY[config.backend]
    except KeyError:
        raise ValueError(
            f"unknown reasoning backend {config.backend!r}; choose one of: {', '.join(available_backends())}"
        ) from None
    return factory(config)


__all__ = [
    "CALL_KINDS",
    "AnswerRequest",
    "AnswerResult",
    "CallLedger",
    "FrontierScores",
    "FrontierScoringRequest",
    "JudgeRequest",
    "JudgeResult",
    "LedgerSnapshot",
    "ReasoningBackend",
    "ReasoningConfig",
    "ReflectionRequest",
    "ReflectionResult",
    "SummaryRequest",
    "SummaryResult",
    "TargetCheck",
    "TargetCheckRequest",
    "available_backends",
    "build_backend",
    "register_backend",
]
