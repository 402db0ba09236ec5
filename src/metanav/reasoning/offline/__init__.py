"""The offline stand-in model: MiniLM sentence embeddings plus explicit rules; no key, no network.

:class:`~metanav.reasoning.offline.backend.OfflineBackend` answers the six calls of the interface
(:mod:`metanav.reasoning.base`); :func:`metanav.reasoning.build_backend` builds it for
``reasoning.backend = "offline"``. The package exports nothing itself, so importing one of its
modules (the description parser, say) does not load the others; each user names the module it needs.

Its modules import the interface at the top of ``metanav.reasoning`` and never the OpenAI client
(:mod:`metanav.reasoning.openai`): the two implementations stay independent, tied only through the
interface (``tests/test_import_boundary.py`` checks it).
"""
