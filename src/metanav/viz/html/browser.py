"""Headless Chromium for checking and photographing the pages (tests, docs screenshots).

Uses Debian's ``chromium`` (``scripts/ensure_system_deps.py`` installs it when it can). Every call
starts a fresh browser with a throw-away profile and no network features (no sync, updates or
background requests), loads the page from disk and lets its script run for a bounded virtual time.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars",
    "--disable-dev-shm-usage",
)


def find_chromium() -> str | None:
    """The path of a Chromium-like browser on PATH, or None."""
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


def _run(args: list[str], timeout_s: float) -> subprocess.CompletedProcess:
    browser = find_chromium()
    if browser is None:
        raise FileNotFoundError("no Chromium on PATH (Debian: apt-get install chromium; scripts/ensure_system_deps.py)")
    with tempfile.TemporaryDirectory(prefix="metanav-chromium-") as profile:
        cmd = [browser, *FLAGS, f"--user-data-dir={profile}", *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, check=False)


def page_url(path: Path, fragment: str = "") -> str:
    return Path(path).resolve().as_uri() + (f"#{fragment}" if fragment else "")


def dump_dom(url: str, budget_ms: int = 5000, timeout_s: float = 60.0) -> str:
    """The page's DOM after its script ran (``--dump-dom`` with ``budget_ms`` of virtual time)."""
    done = _run([f"--virtual-time-budget={int(budget_ms)}", "--dump-dom", url], timeout_s)
    if done.returncode != 0 or not done.stdout.strip():
        raise RuntimeError(f"chromium failed on {url} (exit {done.returncode}): {done.stderr.strip()[-400:]}")
    return done.stdout


def screenshot(url: str, out: Path, width: int = 1280, height: int = 1600, budget_ms: int = 5000,
               timeout_s: float = 60.0) -> Path:
    """A PNG of the page at ``width`` × ``height`` CSS pixels after its script ran."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = _run([f"--virtual-time-budget={int(budget_ms)}", f"--window-size={int(width)},{int(height)}",
                 f"--screenshot={out.resolve()}", url], timeout_s)
    if done.returncode != 0 or not out.is_file():
        raise RuntimeError(f"chromium could not photograph {url} (exit {done.returncode}): {done.stderr.strip()[-400:]}")
    return out
