"""``progress``: the transient progress bar of the long commands."""

from __future__ import annotations

from rich.console import Console
from rich.progress import Progress, ProgressColumn


def transient_bar(console: Console, *columns: str | ProgressColumn) -> Progress:
    """A rich ``Progress`` on ``console`` (default ``columns`` if none) that is removed when it
    ends, and not drawn at all where the console is no terminal (a pipe, a CI log): there its
    closing newline would come before the command's output or its one-line error."""
    return Progress(*columns, console=console, transient=True, disable=not console.is_terminal)
