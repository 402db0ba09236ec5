"""Small wording helpers for messages and reports ("1 episode", "3 episodes")."""

from __future__ import annotations


def plural(count: int, noun: str, plural_form: str | None = None) -> str:
    """``plural(1, "episode") == "1 episode"``, ``plural(3, "episode") == "3 episodes"``;
    the last word is pluralised (``"finished episode"`` → ``"finished episodes"``)."""
    if count == 1:
        return f"{count} {noun}"
    return f"{count} {plural_form or noun + 's'}"
