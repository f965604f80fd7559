"""``compiled``: numba's ``njit`` cached on disk, for the few hot loops that numpy calls cannot
serve without paying their per-call overhead many times over (the planner, marker blobs).

Compiling the planner's kernels takes seconds on a cold cache (and loading them from the cache a
fraction of one), so they are compiled in a background thread started by the first ``ready()``;
until it finishes, callers take their numpy twins of the kernels (same results), or wait for the
kernels with ``ready(wait=True)`` when the work is large.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from typing import Any

from numba import njit


def compiled(func: Callable[..., Any] | None = None, **options: Any) -> Any:
    """``njit(cache=True, nogil=True, **options)`` of ``func`` (also usable as ``@compiled(...)``).

    The cache lives in ``__pycache__``, else ``~/.cache/numba`` or ``NUMBA_CACHE_DIR``; where none
    is writable numba refuses ``cache=True``, so the function is compiled once per process instead.
    """
    if func is None:
        return lambda f: compiled(f, **options)
    try:
        return njit(cache=True, nogil=True, **options)(func)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return njit(nogil=True, **options)(func)


_warmers: list[Callable[[], None]] = []
_lock = threading.Lock()
_state: dict[str, Any] = {"pid": None, "thread": None, "done": threading.Event()}


def on_warm_up(func: Callable[[], None]) -> Callable[[], None]:
    """Register ``func``, which calls its module's kernels once on tiny inputs, for ``ready``."""
    with _lock:
        _warmers.append(func)
        if _state["done"].is_set():  # registered after a finished warm-up: warm again
            _state["thread"], _state["done"] = None, threading.Event()
    return func


def ready(*, wait: bool = False) -> bool:
    """True once every registered kernel is compiled (or loaded from numba's cache).

    The first call starts the compilation in a background thread and returns False;
    ``wait=True`` blocks until it has finished. The thread is a daemon: a process that ends
    sooner does not wait for it; numba writes each function's cache entry as soon as that
    function is compiled (to a temporary file, then renamed), so the work done is kept.
    """
    done: threading.Event = _state["done"]
    if done.is_set():
        return True
    with _lock:
        if _state["pid"] != os.getpid():  # a forked child does not inherit the thread
            _state.update(pid=os.getpid(), thread=None, done=threading.Event())
        if _state["thread"] is None:
            thread = threading.Thread(
                target=_warm_up, args=(_state["done"],), name="tpi_logs.compiled", daemon=True
            )
            _state["thread"] = thread
            thread.start()
        done = _state["done"]
    if wait:
        done.wait()
    return done.is_set()


def _warm_up(done: threading.Event) -> None:
    """Run every registered warm-up (also those registered meanwhile), then set ``done``."""
    try:
        i = 0
        while True:
            with _lock:
                if i >= len(_warmers):
                    break
                func = _warmers[i]
            func()
            i += 1
    finally:
        done.set()
