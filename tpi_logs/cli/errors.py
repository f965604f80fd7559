"""Errors that reach the command line, as one line: a library argument becomes its flag, an
OS or SQLite error names its file, a usage error its command."""

import sqlite3
import sys
from typing import Any

import typer

from tpi_logs.errors import InvalidArgumentError, TpiError

TRACEBACK_VAR = "TPI_LOGS_TRACEBACK"
"""Set to 1: an error that is not the user's (a bug) raises with its traceback."""


FLAGS: dict[str, str] = {
    "space": "--space",
    "route": "--route",
    "top": "--top",
    "fuse": "--fuse",
    "lam": "--lam",
    "radius": "--radius",
    "scheduler": "--scheduler",
    "workers": "--workers",
    "port": "--port",
    "web_port": "--web-port",
    "marker_source": "--markers",
    "experiments": "--experiments",
    "subjects": "--subjects",
    "fmt": "--format",
}
"""Library argument → the option that sets it, for messages."""


def message(exc: TpiError) -> str:
    """The error's message in the command line's words: an argument becomes its flag."""
    text = str(exc)
    argument = getattr(exc, "argument", None) if isinstance(exc, InvalidArgumentError) else None
    if argument in FLAGS and text.startswith(argument):
        return FLAGS[argument] + text[len(argument) :]
    return text


def error_line(exc: BaseException) -> str:
    """One line for an error that reached the command line: the path and the cause."""
    if isinstance(exc, TpiError):
        return message(exc)
    if isinstance(exc, OSError):
        where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
        cause = exc.strerror or str(exc) or type(exc).__name__
        return f"{where}: {cause}" if where else cause
    if isinstance(exc, sqlite3.Error):
        return f"template store: {exc} (SQLite {type(exc).__name__})"
    if isinstance(exc, MemoryError):
        return "out of memory (try smaller inputs or options)"
    return (
        f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())} "
        f"(set {TRACEBACK_VAR}=1 to see the traceback, and please report it)"
    )


def is_usage_error(exc: BaseException) -> bool:
    """Click's (typer's) usage errors: they carry a message to format and an exit code."""
    return hasattr(exc, "format_message") and hasattr(exc, "exit_code")


def usage_error(exc: Any) -> None:
    """One line naming the command and the problem, exit 2; no arguments at all: the help."""
    message = " ".join(exc.format_message().split())
    ctx = getattr(exc, "ctx", None)
    if not message and ctx is not None:
        typer.echo(ctx.get_help())
        sys.exit(0)
    where = f"{ctx.command_path}: " if ctx is not None else ""
    hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
    typer.echo(f"error: {where}{message}{hint}", err=True)
    sys.exit(exc.exit_code)
