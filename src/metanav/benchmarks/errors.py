"""The one error the benchmark loaders raise for a file that does not match its format."""

from __future__ import annotations


class DatasetFormatError(ValueError):
    """A benchmark file with a missing, wrong-typed or inconsistent field.

    The message names the file, the episode (when the problem is inside one) and the field path, so a
    user with a 36-scene download can find the broken entry without a debugger. The three parts are
    also kept as attributes for programs (``metanav dataset-info`` reports them as JSON).
    """

    def __init__(self, source: str, problem: str, episode: str | None = None, field: str | None = None):
        self.source = str(source)
        self.problem = problem
        self.episode = episode
        self.field = field
        parts = [self.source]
        if episode is not None:
            parts.append(f"episode {episode}")
        if field is not None:
            parts.append(f"field {field!r}")
        super().__init__(": ".join(parts) + f": {problem}")

    def to_dict(self) -> dict[str, str | None]:
        return {"file": self.source, "episode": self.episode, "field": self.field, "problem": self.problem}


class DatasetWarning(UserWarning):
    """Something a loader skipped in a well-formed file (e.g. an episode whose every task was dropped
    by the benchmark's own rules). ``metanav dataset-info`` counts these."""
