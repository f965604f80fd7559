"""Terminal output of ``templates list|show|rm``: a table, a tree of details, or JSON."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from tpi_logs.store import TemplateSummary

Echo = Callable[[str], None]


def print_templates(
    summaries: Sequence[TemplateSummary], store: Path, echo: Echo, *, as_json: bool = False
) -> None:
    """The templates as a table and a count line, or as a JSON list."""
    if as_json:
        echo(json.dumps([s.to_json() for s in summaries], indent=2))
        return
    table = Table("id", "exp", "subj", "trial", "steps", "s", "features", "created", "source")
    for s in summaries:
        table.add_row(
            s.id,
            *map(str, (s.labels.experiment, s.labels.subject, s.labels.trial, s.steps)),
            f"{s.duration:.2f}",
            "/".join(str(n) for n in s.features.values()),
            s.created,
            s.source,
        )
    Console(width=200).print(table)
    echo(f"{len(summaries)} template(s) in {store}")


def print_details(details: dict[str, Any], echo: Echo, *, as_json: bool = False) -> None:
    """One template's details (``store.template_details``) as an indented tree, or strict JSON."""
    if as_json:
        echo(json.dumps(details, indent=2, allow_nan=False))
        return
    for line in tree_lines(details):
        echo(line)


def tree_lines(value: dict[str, Any], indent: str = "") -> list[str]:
    """``key: value`` lines, nested dicts indented by two spaces, lists joined by commas."""
    lines = []
    for key, item in value.items():
        if isinstance(item, dict):
            lines += [f"{indent}{key}:", *tree_lines(item, indent + "  ")]
        else:
            shown = ", ".join(map(str, item)) if isinstance(item, list) else item
            lines.append(f"{indent}{key}: {shown}")
    return lines


def removed_line(removed: TemplateSummary) -> str:
    """What ``templates rm`` removed, in one line."""
    labels = removed.labels
    return (
        f"removed {removed.id} (experiment {labels.experiment}, subject {labels.subject}, "
        f"trial {labels.trial}, {removed.steps} steps, from {removed.source})"
    )
