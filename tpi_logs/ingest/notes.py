"""Ingest warnings: each with a kind, so a file's warnings fit one summary line of counts."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Note:
    """One warning about a log: the full sentence, and what it counts under which label.

    ``count`` adds up over the notes of one ``label`` in the summary (``None``: shown once, no
    number), e.g. two long gaps give ``2 marker gaps longer than 5 frames bridged``.
    """

    label: str
    text: str
    count: int | None = 1

    def __str__(self) -> str:
        return self.text


def summary(notes: Sequence[Note]) -> str:
    """The notes of one log as counts per label, in the order they first appear."""
    totals: dict[str, int | None] = {}
    for note in notes:
        before = totals.get(note.label, 0)
        totals[note.label] = None if note.count is None else (before or 0) + note.count
    return ", ".join(label if n is None else f"{n} {label}" for label, n in totals.items())
