"""Child processes end with the command that started them: worker pools and the rerun server.

On Linux a child asks the kernel for a signal when its parent dies (``prctl(PR_SET_PDEATHSIG)``),
so even a ``kill -9`` of the command takes its workers along; elsewhere the parent's signal
handlers (:func:`terminate_on_signals`) are the only guard. Pool workers also ignore Ctrl-C: the
parent receives it, stops the pool and exits, instead of every worker printing a traceback.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["die_with_parent", "pool_worker", "terminate_on_signals"]

_PR_SET_PDEATHSIG = 1
_forker = os.getpid()
"""The process that forked this one, as it was just before the fork (this one's own pid in a
process that was not forked since it imported this module)."""


def _note_forker() -> None:
    global _forker
    _forker = os.getpid()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_note_forker)  # the child inherits the parent's pid


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """Ask for ``sig`` when the parent process dies (Linux; elsewhere nothing).

    Call it in the child (a pool initializer, ``Popen(preexec_fn=...)``). If the parent died
    before the call (between the fork and the call, when ``os.getppid()`` already names the
    process that adopted the child), the child exits now.
    """
    if not sys.platform.startswith("linux"):
        return
    import ctypes  # here: only a child process pays for it
    import ctypes.util

    parent = _forker if _forker != os.getpid() else os.getppid()
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    if os.getppid() != parent:  # orphaned before prctl took effect
        os._exit(1)


def pool_worker(initializer: Callable[..., Any] | None = None, *args: Any) -> None:
    """A pool initializer: die with the parent, leave Ctrl-C to it, then run ``initializer``.

    A forked worker inherits the parent's Python handlers (:func:`terminate_on_signals` turns
    SIGTERM into ``SystemExit``, which a pool worker would catch in its task and outlive):
    SIGTERM and SIGHUP go back to their default, ending the worker.
    """
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, signal.SIG_DFL)
    die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        initializer(*args)


def _raise_exit(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def terminate_on_signals() -> Iterator[None]:
    """Within the block SIGTERM (and SIGHUP) unwind like an exception, so ``finally`` clauses stop
    the workers and remove temporaries; the previous handlers come back afterwards."""
    previous = {}
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is None:
            continue
        try:
            previous[sig] = signal.signal(sig, _raise_exit)
        except ValueError:  # not the main thread: the handlers cannot be set
            break
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
