"""On-disk response cache (SQLite), keyed by a SHA-256 of the full request.

The key covers everything that determines an answer: endpoint, model, messages (images included, as
their base64 text), sampling parameters. A rerun of an experiment then sends nothing and sees the
very same answer texts, so its decisions are bit-identical. Modes (``ReasoningConfig.cache_mode``):

* ``off`` — no cache;
* ``read-write`` — answer from the cache when present, else ask and store;
* ``record`` — always ask, store (refresh a recording);
* ``replay`` — only the cache; a miss raises :class:`~metanav.reasoning.base.CacheMissError`.

Several worker processes may share one file (WAL journal, busy timeout); a connection is opened per
process, lazily, because SQLite connections must not cross a fork.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any

CACHE_MODES = ("off", "read-write", "record", "replay")


def request_key(payload: dict[str, Any]) -> str:
    """SHA-256 over canonical JSON (sorted keys, no whitespace) of the request payload."""
    blob = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


class ResponseCache:
    """``get(key) -> dict | None`` and ``put(key, kind, model, response)`` over one SQLite file."""

    def __init__(self, path: str | Path, mode: str) -> None:
        if mode not in CACHE_MODES:
            raise ValueError(f"cache mode must be one of {CACHE_MODES}, got {mode!r}")
        self.path = Path(path)
        self.mode = mode
        self._conn: sqlite3.Connection | None = None
        self._pid = -1
        self._lock = threading.Lock()
        if mode == "replay" and not self.path.is_file():
            raise FileNotFoundError(f"replay mode needs a recorded cache, but {self.path} does not exist")

    @property
    def reads(self) -> bool:
        return self.mode in ("read-write", "replay")

    @property
    def writes(self) -> bool:
        return self.mode in ("read-write", "record")

    def _connection(self) -> sqlite3.Connection:
        if self._conn is None or self._pid != os.getpid():
            if self.mode != "replay":
                self.path.parent.mkdir(parents=True, exist_ok=True)
            conn = sqlite3.connect(str(self.path), timeout=30.0, check_same_thread=False)
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute(
                "CREATE TABLE IF NOT EXISTS responses (key TEXT PRIMARY KEY, kind TEXT, model TEXT, "
                "response TEXT NOT NULL, created REAL)"
            )
            conn.commit()
            self._conn, self._pid = conn, os.getpid()
        return self._conn

    def get(self, key: str) -> dict[str, Any] | None:
        if not self.reads:
            return None
        with self._lock:
            row = self._connection().execute("SELECT response FROM responses WHERE key = ?", (key,)).fetchone()
        return None if row is None else json.loads(row[0])

    def put(self, key: str, kind: str, model: str, response: dict[str, Any]) -> None:
        if not self.writes:
            return
        blob = json.dumps(response, sort_keys=True, allow_nan=False)
        with self._lock:
            conn = self._connection()
            conn.execute(
                "INSERT OR REPLACE INTO responses (key, kind, model, response, created) VALUES (?, ?, ?, ?, ?)",
                (key, kind, model, blob, time.time()),
            )
            conn.commit()

    def __len__(self) -> int:
        with self._lock:
            return int(self._connection().execute("SELECT COUNT(*) FROM responses").fetchone()[0])

    def close(self) -> None:
        with self._lock:
            if self._conn is not None and self._pid == os.getpid():
                self._conn.close()
            self._conn = None

    def __repr__(self) -> str:
        return f"ResponseCache(path={str(self.path)!r}, mode={self.mode!r})"
