"""``compiled``: one process at a time compiles a module's kernels; the others wait, then load
them, and a process needing another module's kernels compiles those meanwhile."""

from __future__ import annotations

import contextlib
import fcntl
import select
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tpi_logs.compiled import lock_path

PLANNER = "tpi_logs.imitation.kernels"
MARKERS = "tpi_logs.vision.blobs"
BOTH = (
    "import numpy as np, tpi_logs.imitation.fast, tpi_logs.compiled as c; "
    "from tpi_logs.vision.markers import detect_markers; c.ready(); "
    "detect_markers(np.zeros((240, 320, 3), np.uint8), compiled=True); "
    "print('markers', flush=True); c.ready(wait=True); print('planner')"
)
"""The planner's kernels warmed up in compiled's background thread while the main thread makes a
deferred kernel's first call (the marker kernel's, with no warm-up)."""


def _waits_for_a_lock(pid: int, within: float = 120.0, *, main: bool = False) -> bool:
    """Whether a thread of the process (``main``: its main thread) is seen blocked in flock
    within ``within`` s (Linux)."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        tasks = [Path(f"/proc/{pid}/task/{pid}")] if main else Path(f"/proc/{pid}/task").iterdir()
        for task in tasks:
            with contextlib.suppress(OSError):  # a thread that ended meanwhile
                if (task / "wchan").read_text().strip() == "locks_lock_inode_wait":
                    return True
        time.sleep(0.05)
    return False


@contextlib.contextmanager
def _hold(module: str) -> Iterator[None]:
    """The compile lock of ``module``, held as a process compiling its kernels holds it."""
    lock_path(module).parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path(module), "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _warming(code: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)


@contextlib.contextmanager
def _killed_on_failure(warming: subprocess.Popen[str]) -> Iterator[None]:
    """Kill ``warming`` when the block fails (an assertion, a timeout), then let it fail."""
    try:
        yield
    except BaseException:
        warming.kill()
        raise


def _waiting(warming: subprocess.Popen[str], *, main: bool = False) -> None:
    """Assert that ``warming`` (``main``: its main thread) is seen blocked on a lock, the process
    not done."""
    with _killed_on_failure(warming):
        assert _waits_for_a_lock(warming.pid, main=main)
        assert warming.poll() is None


def _says(warming: subprocess.Popen[str], line: str, timeout: float = 300) -> None:
    """Assert that ``warming`` prints ``line`` next, within ``timeout`` s, and goes on."""
    with _killed_on_failure(warming):
        assert select.select([warming.stdout], [], [], timeout)[0], f"no {line!r} in {timeout} s"
        assert warming.stdout.readline().strip() == line  # type: ignore[union-attr]
        assert warming.poll() is None


def _warm(warming: subprocess.Popen[str], said: str, timeout: float = 600) -> None:
    """Assert that ``warming`` ends within ``timeout`` s, having printed ``said`` last."""
    with _killed_on_failure(warming):
        out, _ = warming.communicate(timeout=timeout)
    assert warming.returncode == 0 and out.strip() == said


LINUX_WCHAN = pytest.mark.skipif(
    not Path("/proc/self/wchan").exists(), reason="needs Linux's /proc wchan"
)


@pytest.mark.slow
@LINUX_WCHAN
def test_each_kernel_module_waits_for_its_own_compile_lock_and_not_for_another_modules() -> None:
    """A process started while another holds the planner's and the marker kernel's compile
    locks: the marker kernel's first call (its main thread) waits while its module's lock is
    held, and finishes while the planner's is still held (were it waiting for the planner's lock
    too, it would not end while that is held); the planner's warm-up (compiled's background
    thread, started first) waits for the process that holds its lock, and finishes once that is
    released. One process for both: an interpreter start and numba's import, ~1.5 s of CPU,
    fewer than one process each."""
    with _hold(PLANNER):
        with _hold(MARKERS):
            warming = _warming(BOTH)
            _waiting(warming, main=True)
        _says(warming, "markers")  # the planner's lock still held
        _waiting(warming)  # the warm-up thread
    _warm(warming, "planner")


def test_the_lock_is_reentrant_in_a_thread_and_held_against_other_threads() -> None:
    import threading

    from tpi_logs.compiled import compile_lock

    entered = threading.Event()
    with compile_lock(PLANNER), compile_lock(MARKERS):  # a kernel's first call in a warm-up
        def take() -> None:
            with compile_lock(PLANNER):
                entered.set()

        other = threading.Thread(target=take)
        other.start()
        assert not entered.wait(0.5)  # the other thread waits while this one holds it
    assert entered.wait(30)
    other.join()


def test_the_lock_lives_in_numbas_cache_folder_when_one_is_set(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert lock_path(PLANNER).parent == tmp_path
    assert lock_path(PLANNER) != lock_path(MARKERS)
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert lock_path(PLANNER).parent != tmp_path
