"""The exceptions of tpi-logs: one class per layer, all under `TpiError`.

The command line prints any `TpiError` as one line (``error: <message>``) and exits non-zero;
library messages speak of arguments and files, the CLI translates arguments into flags.
"""

from __future__ import annotations

__all__ = [
    "InvalidArgumentError",
    "LogError",
    "NoTemplateError",
    "OutputError",
    "StoreError",
    "TpiError",
]


class TpiError(Exception):
    """A user-facing error: bad input, a missing file, a problem the user can fix."""


class InvalidArgumentError(TpiError, ValueError):
    """An argument outside its domain (wrong shape, NaN, out of range); the message names it.

    ``argument`` is the name of the argument when the message starts with it, so a front end
    can say it in its own words (the CLI puts the option's flag in its place).
    """

    def __init__(self, message: str, *, argument: str | None = None) -> None:
        super().__init__(message)
        self.argument = argument


class _PathError(TpiError):
    def __init__(self, path: object, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = path
        self.problem = problem

    def __reduce__(self) -> tuple[type, tuple[object, str]]:
        """Rebuilt from the path and problem, so the error survives a worker process's pipe (a
        pool worker's exception is pickled back to the caller)."""
        return type(self), (self.path, self.problem)


class LogError(_PathError):
    """A log file that cannot be read as the log contract expects; names the file."""


class StoreError(_PathError):
    """The template store cannot be opened, read or written, or holds a corrupt row."""


class OutputError(_PathError):
    """An output location that is refused (exists, is a folder of another kind) or unwritable."""


class NoTemplateError(TpiError):
    """No stored template can plan the task: the store is empty, or none fits the scene."""
