"""Running ``tpi-logs`` as a user does: in this process (the default) or in a fresh one.

:func:`tpi` calls the console entry point, :func:`tpi_logs.cli.run`, in the test's process with
the arguments, environment, working folder and standard input of the call, and hands back what a
subprocess would: the exit code and everything written to stdout and stderr. It saves the
interpreter start and the imports of a fresh process on each call (numpy, OpenCV, rerun, the
compiled kernels), most of a command test's time. An exception that escapes ``run`` (a bug the
entry point did not turn into one line) is raised into the test, where a subprocess would print
its traceback.

:func:`tpi_process` runs ``python -m tpi_logs`` in a new process, for what only a process shows:
the installed entry point, signals and kills, a hung file sink behind a timeout.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

from tpi_logs.cli import run

__all__ = ["tpi", "tpi_process"]

Ran = subprocess.CompletedProcess[str]


def tpi(
    *args: object,
    cwd: Path | None = None,
    env: Mapping[str, str] | None = None,
    stdin: str | None = None,
    unset: Iterable[str] = (),
) -> Ran:
    """``tpi-logs ARGS`` in this process; ``env`` is added to the environment for the call and
    the variables ``unset`` are removed from it."""
    argv = ["tpi-logs", *map(str, args)]
    out, err = _Stream(), _Stream()
    code: int | str | None = 0
    with _called(argv, cwd, env, unset, stdin, out, err):
        try:
            run()
        except SystemExit as exc:
            code = exc.code
    if isinstance(code, str):  # sys.exit("message"): Python prints it and exits 1
        err.write(code + "\n")
        code = 1
    return subprocess.CompletedProcess(argv, code or 0, out.text(), err.text())


def tpi_process(
    *args: object,
    cwd: Path | None = None,
    env: Mapping[str, str] | None = None,
    stdin: str | None = None,
    timeout: float = 600,
) -> Ran:
    """``python -m tpi_logs ARGS`` in a new process (the test fails on a traceback)."""
    done = subprocess.run(
        [sys.executable, "-m", "tpi_logs", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        input=stdin,
        env={**os.environ, **(env or {})},
    )
    assert "Traceback" not in done.stdout + done.stderr, done.stderr
    return done


class _Stream(io.TextIOWrapper):
    """A text stream over bytes (so ``.buffer`` works), not a terminal, read back at the end."""

    def __init__(self, data: str = "") -> None:
        super().__init__(io.BytesIO(data.encode()), encoding="utf-8", write_through=True)

    def text(self) -> str:
        self.flush()
        return self.buffer.getvalue().decode()  # type: ignore[attr-defined]


@contextlib.contextmanager
def _called(
    argv: list[str],
    cwd: Path | None,
    env: Mapping[str, str] | None,
    unset: Iterable[str],
    stdin: str | None,
    out: _Stream,
    err: _Stream,
) -> Iterator[None]:
    """The process state of one command line, restored afterwards."""
    saved_argv, saved_env, saved_cwd = sys.argv, dict(os.environ), os.getcwd()
    saved_streams = sys.stdin, sys.stdout, sys.stderr
    try:
        sys.argv = argv
        os.environ.update(env or {})
        for name in unset:
            os.environ.pop(name, None)
        if cwd is not None:
            os.chdir(cwd)
        sys.stdin, sys.stdout, sys.stderr = _Stream(stdin or ""), out, err
        yield
    finally:
        sys.stdin, sys.stdout, sys.stderr = saved_streams
        os.chdir(saved_cwd)
        os.environ.clear()
        os.environ.update(saved_env)
        sys.argv = saved_argv
