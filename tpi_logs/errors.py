"""Errors that the command line reports as one line, without a traceback."""

from __future__ import annotations


class TpiError(Exception):
    """A user-facing error: bad input, a missing file, a problem the user can fix."""


class LogError(TpiError):
    """A log file that cannot be read as the log contract expects; names the file."""

    def __init__(self, path: object, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = path
        self.problem = problem
