"""The OpenAI-compatible client and everything that protects a run from a bad endpoint.

:class:`~metanav.reasoning.openai.backend.OpenAIBackend` makes the six calls of the interface
(:mod:`metanav.reasoning.base`) over any chat-completions endpoint; :func:`metanav.reasoning.build_backend`
builds it for ``reasoning.backend = "openai"``. Around it: :mod:`~metanav.reasoning.openai.wire` (what
a raw body is), :mod:`~metanav.reasoning.openai.sanitize` (answers cleaned on arrival),
:mod:`~metanav.reasoning.openai.breaker` and :mod:`~metanav.reasoning.openai.time_budget` (failing
fast, bounded model time), :mod:`~metanav.reasoning.openai.health` (the preflight) and
:mod:`~metanav.reasoning.openai.images` (views as data URLs). The package exports nothing itself, so
importing one of its modules does not load the ``openai`` package for the others; each user names the
module it needs.

Its modules import the interface at the top of ``metanav.reasoning`` and never the offline stand-in
(:mod:`metanav.reasoning.offline`): the two implementations stay independent, tied only through the
interface (``tests/test_import_boundary.py`` checks it).
"""
