"""``compiled``: numba's ``njit`` cached on disk, for the few hot loops that numpy calls cannot
serve without paying their per-call overhead many times over (the planner, marker blobs).

Compiling the planner's kernels takes seconds on a cold cache (and loading them from the cache a
fraction of one), so they are compiled in a background thread started by the first ``ready()``;
until it finishes, callers run the kernels' plain-Python twins (same results) or, when the work
is large, wait for them with ``ready(wait=True)``. ``compiled(defer=True)`` kernels do not even
import numba until that thread (or a first call) needs them. Inside ``numpy_paths()`` nothing
is compiled or loaded: callers take their numpy paths (the kernels' oracles), for work too
small to repay numba's import and cache loading. One process at a time compiles (a file lock,
:func:`compile_lock`, one per kernel module): several commands or workers started on a cold
cache wait for the first instead of each compiling the same kernels, and then load them from the
cache, while a process that needs another module's kernels compiles those meanwhile.
"""

from __future__ import annotations

import contextvars
import hashlib
import os
import tempfile
import threading
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # not POSIX: no lock, each process compiles for itself
    fcntl = None  # type: ignore[assignment]


def compiled(func: Callable[..., Any] | None = None, *, defer: bool = False, **options: Any) -> Any:
    """``njit(cache=True, nogil=True, **options)`` of ``func`` (also usable as ``@compiled(...)``).

    The cache lives in ``__pycache__``, else ``~/.cache/numba`` or ``NUMBA_CACHE_DIR``; where none
    is writable numba refuses ``cache=True``, so the function is compiled once per process instead.
    With ``defer=True`` the result is a ``Deferred``: numba is imported and the dispatchers made
    on first use.
    """
    if func is None:
        return lambda f: compiled(f, defer=defer, **options)
    if defer:
        return Deferred(func, options)
    return _njit(func, options)


def _njit(func: Callable[..., Any], options: dict[str, Any]) -> Any:
    from numba import njit

    try:
        return njit(cache=True, nogil=True, **options)(func)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return njit(nogil=True, **options)(func)


_making = threading.Lock()  # held while dispatchers are made (importing numba)


class Deferred:
    """A kernel whose numba dispatcher is made on first use; ``py_func`` is the Python function.

    Making one makes every deferred kernel of its module and puts the dispatchers in the
    module's namespace in their place, so that compiled kernels call compiled kernels.
    """

    def __init__(self, func: Callable[..., Any], options: dict[str, Any]) -> None:
        self.py_func = func
        self.options = options
        self.made: Any = None
        self.first = True
        self.__name__ = func.__name__
        self.__doc__ = func.__doc__

    def dispatcher(self) -> Any:
        """The numba dispatcher (made, with its module's, on the first call)."""
        if self.made is None:
            with _making:
                space = self.py_func.__globals__
                for name, value in list(space.items()):
                    if isinstance(value, Deferred) and value.made is None:
                        value.made = _njit(value.py_func, value.options)
                    if isinstance(value, Deferred):
                        space[name] = value.made
        return self.made

    def __call__(self, *args: Any) -> Any:
        if self.first:  # numba compiles (or loads) at a kernel's first call: one process at a time
            with compile_lock(self.py_func.__module__):
                result = self.dispatcher()(*args)
            self.first = False
            return result
        return self.made(*args)


def twins(space: dict[str, Any]) -> types.SimpleNamespace:
    """A kernel module's namespace ``space`` (its ``globals()``) with every kernel replaced by its
    plain-Python function, bound to the new namespace so that twins call twins: the same
    arithmetic in the same order as the compiled code, hence the same bits, without numba."""
    twin = dict(space)
    for name, value in space.items():
        py = getattr(value, "py_func", None)
        if py is not None:
            twin[name] = types.FunctionType(py.__code__, twin, name, py.__defaults__)
    return types.SimpleNamespace(**twin)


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


_numpy = contextvars.ContextVar("tpi_logs.compiled.numpy", default=False)


@contextmanager
def numpy_paths() -> Iterator[None]:
    """Within this context (of this thread), ``ready()`` is False and starts nothing, and
    ``numpy_only()`` is True: the callers take their numpy paths and numba is not imported.

    For a process that plans a few times only (``tpi-logs plan``): numba's import and loading
    the kernels from its cache (~0.5 s of CPU) cost more than the plans on the numpy path.
    """
    token = _numpy.set(True)
    try:
        yield
    finally:
        _numpy.reset(token)


def numpy_only() -> bool:
    """True inside ``numpy_paths()``."""
    return _numpy.get()


def ready(*, wait: bool = False) -> bool:
    """True once every registered kernel is compiled (or loaded from numba's cache).

    The first call starts the compilation in a background thread and returns False;
    ``wait=True`` blocks until it has finished. Inside ``numpy_paths()`` it is False at once.
    The thread is a daemon: a process that ends sooner does not wait for it; numba writes each
    function's cache entry as soon as that function is compiled (to a temporary file, then
    renamed), so the work done is kept.
    """
    if _numpy.get():
        return False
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


def lock_path(module: str = "tpi_logs") -> Path:
    """The file whose lock a process compiling the kernels of ``module`` holds: one per user,
    installed copy of tpi-logs (whose kernels share one numba cache) and kernel module, in
    ``NUMBA_CACHE_DIR`` when set, else in the temporary folder. Another checkout compiles its own
    kernels without waiting, and so does a process that needs another module's kernels."""
    folder = os.environ.get("NUMBA_CACHE_DIR") or tempfile.gettempdir()
    install = hashlib.sha256(str(Path(__file__).resolve().parent).encode()).hexdigest()[:12]
    return Path(folder) / f"tpi-logs-compile-{os.getuid()}-{install}-{module}.lock"


_guard = threading.Lock()  # guards _modules
_modules: dict[str, threading.Lock] = {}  # per kernel module: the thread of this process holding it
_local = threading.local()  # .depth: nesting of compile_lock in this thread


def _reset_after_fork() -> None:  # a forked child holds nothing, whatever its parent's threads did
    global _guard, _modules
    _guard, _modules = threading.Lock(), {}
    _local.depth = 0


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_reset_after_fork)


@contextmanager
def compile_lock(module: str = "tpi_logs") -> Iterator[None]:
    """Hold the machine-wide lock on compiling ``module``'s kernels (waiting for another process
    or thread that holds it); where the lock file cannot be made, go on without it.

    Within a thread that holds one already (a warm-up calling a kernel's first call, a kernel
    compiling another module's) it takes nothing more: a thread never waits while it holds a
    lock, so no two can wait for each other; at worst two processes compile the same function,
    and numba writes its cache entries atomically.
    """
    depth = getattr(_local, "depth", 0)
    if depth:
        _local.depth = depth + 1
        try:
            yield
        finally:
            _local.depth = depth
        return
    with _guard:
        held = _modules.setdefault(module, threading.Lock())
    with held:
        _local.depth = 1
        try:
            with _file_lock(lock_path(module)):
                yield
        finally:
            _local.depth = 0


@contextmanager
def _file_lock(path: Path) -> Iterator[None]:
    if fcntl is None:
        yield
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle = open(path, "a")  # noqa: SIM115 - closed below, after the lock is released
    except OSError:
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _warm_up(done: threading.Event) -> None:
    """Run every registered warm-up (also those registered meanwhile), each under its module's
    compile lock, then set ``done``."""
    try:
        i = 0
        while True:
            with _lock:
                if i >= len(_warmers):
                    break
                func = _warmers[i]
            with compile_lock(func.__module__):
                func()
            i += 1
    finally:
        done.set()
