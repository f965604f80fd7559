"""``compiled``: numba's ``njit`` cached on disk, for the few hot loops that numpy calls cannot
serve without paying their per-call overhead many times over (routing, marker blobs)."""

from __future__ import annotations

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
