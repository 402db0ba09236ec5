"""How scores are printed in ``report.md`` and ``report.html``: percentages, bootstrap CIs, latencies.

The Markdown report (:mod:`metanav.evaluation.scoring.report`) and the run page
(:mod:`metanav.viz.html.run_page`) print the same numbers the same way. The helpers live here, apart
from both, because the report writes the run page: the page taking them from the report would make
the two import each other. ``–`` stands for a number a run does not have.
"""

from __future__ import annotations

from typing import Any

# Paper Table 6 rows, in the paper's words.
LATENCY_LABELS = {
    "projection": "Point cloud projection (D1)",
    "fusion": "Memory fusion (D1)",
    "scoring": "Unified scoring & penalty (D2)",
    "vlm": "VLM inference (D2)",
    "reflection": "Reflection & summary (D3)",
}


# A bootstrap over whole episodes needs at least this many: resampling one episode gives back that
# episode, a zero-width "interval" that says nothing about the spread.
MIN_CI_EPISODES = 2
NO_CI_RULE = (f"Intervals and shown / not-shown verdicts need at least {MIN_CI_EPISODES} episodes; "
              "a number from fewer is printed without them.")


def no_ci(episodes: int) -> str:
    """The note printed instead of an interval: ``(1 episode: no CI)``."""
    return f"({episodes} episode{'' if episodes == 1 else 's'}: no CI)"


def has_ci(block: dict[str, Any]) -> bool:
    """Whether a block's interval is printed: it came from at least :data:`MIN_CI_EPISODES` episodes
    (a block that does not say how many is taken at its word)."""
    return int(block.get("episodes", MIN_CI_EPISODES)) >= MIN_CI_EPISODES


# the "vlm" row when no VLM ran: the offline backend scores frontiers with a MiniLM text embedder
OFFLINE_VLM_LABEL = "Frontier scoring, offline MiniLM scorer (D2; no VLM)"


def latency_label(key: str, reasoning: str | None = None) -> str:
    """A latency row's name; the ``vlm`` row of an offline run says the offline scorer ran, not a VLM."""
    if key == "vlm" and reasoning == "offline":
        return OFFLINE_VLM_LABEL
    return LATENCY_LABELS.get(key, key)


def pct(value: float | None, digits: int = 1) -> str:
    return "–" if value is None else f"{100.0 * value:.{digits}f}"


def num(value: float | None, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def with_ci(block: dict[str, Any] | None, scale: float = 100.0) -> str:
    """``mean [low, high]`` of a headline block, scaled (100 for fractions, 1 for percentages);
    ``mean (1 episode: no CI)`` from fewer than :data:`MIN_CI_EPISODES` episodes."""
    if not block or block.get("mean") is None:
        return "–"
    if not has_ci(block):
        return f"{block['mean'] * scale:.1f} {no_ci(int(block['episodes']))}"
    mean, low, high = (block[k] * scale for k in ("mean", "ci_low", "ci_high"))
    return f"{mean:.1f} [{low:.1f}, {high:.1f}]"


def ms(value: float | None) -> str:
    if value is None:
        return "–"
    return f"{value / 1000.0:.2f} s" if value >= 1000.0 else f"{value:.1f} ms"
