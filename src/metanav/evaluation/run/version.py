"""A fingerprint of the code that produced a result.

Results are only comparable when every episode of a run (and every row of an ablation) ran the same
code: a generator or agent change halfway through silently mixes versions — and for the embedded
benchmark it can even regenerate a different house under the goals of an episode made before the
change. Each worker hashes the package's sources (``*.py``, ``*.yaml``, prompt files) when it
starts; every record carries the hash, the summary lists the hashes behind it and the report warns
when there is more than one.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

import metanav

_SUFFIXES = (".py", ".yaml", ".txt", ".md", ".json")


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """The fingerprint of the sources as this process first saw them (what it imported)."""
    return current_fingerprint()


def current_fingerprint() -> str:
    """12 hex digits of SHA-256 over the package's source files now (path and content, sorted)."""
    root = Path(metanav.__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in _SUFFIXES and "__pycache__" not in p.parts):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:12]
