"""The program: the command tree run with one-line errors, and the fast exit after it."""

import atexit
import functools
import os
import sqlite3
import sys
import threading

import typer

from tpi_logs.cli.app import app
from tpi_logs.cli.errors import TRACEBACK_VAR, error_line, is_usage_error, usage_error
from tpi_logs.cli.help import type_labels
from tpi_logs.cli.values import light_values
from tpi_logs.errors import TpiError


@functools.cache
def _command() -> "typer.core.TyperGroup":
    """The command tree with the light value converters and type labels, built once per process
    (~10 ms; click makes a new context for each ``main`` call, the tree holds no state of one)."""
    return type_labels(light_values(typer.main.get_command(app)))


def run() -> None:
    """The command line (``program`` runs it as a program): any error becomes one line on stderr
    and a non-zero exit code.

    Usage errors (an unknown option, a value of the wrong type) exit 2, everything else 1.
    ``$TPI_LOGS_TRACEBACK=1`` lets errors that are not the user's (a bug) raise with their
    traceback instead.
    """
    try:
        command = _command()
        code = command.main(prog_name="tpi-logs", standalone_mode=False)
    except typer.Abort:
        typer.echo("error: aborted", err=True)
        sys.exit(130)
    except Exception as exc:
        if is_usage_error(exc):
            usage_error(exc)
        if not isinstance(exc, TpiError | OSError | sqlite3.Error | MemoryError) and os.environ.get(
            TRACEBACK_VAR
        ):
            raise
        typer.echo(f"error: {error_line(exc)}", err=True)
        sys.exit(1)
    sys.exit(code or 0)


def program() -> None:
    """``run()`` as a program (``python -m tpi_logs``, the ``tpi-logs`` script): once the command
    is done, the exit handlers run and the output streams are flushed as at any exit, then the
    process ends without tearing the interpreter down (freeing every module and object: ~0.1 s
    of CPU after a plan, as much as its matching and planning together). Every file a command
    writes is closed and renamed into place before ``run`` returns. A process that loaded
    rerun ends the ordinary way (its recording sinks flush in the interpreter's own teardown),
    as does one with a thread that is not a daemon still running (the teardown joins it), one
    run under a profiler or debugger (``python -m cProfile -m tpi_logs``: it writes its output
    after the teardown), and so does an error that escapes ``run`` with its traceback."""
    try:
        run()
        code: object = 0
    except SystemExit as exc:
        code = exc.code
    others = [t for t in threading.enumerate() if t is not threading.main_thread()]
    watched = sys.getprofile() is not None or sys.gettrace() is not None  # cProfile, a debugger
    if "rerun" in sys.modules or watched or any(not t.daemon for t in others):
        sys.exit(code)  # the teardown joins those threads; a profiler writes its output after it
    if code is not None and not isinstance(code, int):
        print(code, file=sys.stderr)  # what sys.exit does with a message
        code = 1
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed pipe (``| head``): Python's own exit status then
        code = code or 120
    os._exit(code or 0)
