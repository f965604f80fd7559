"""``compiled``: one process at a time compiles a module's kernels; the others wait, then load
them, and a process needing another module's kernels compiles those meanwhile."""

from __future__ import annotations

import contextlib
import fcntl
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tpi_logs.compiled import lock_path

PLANNER = "tpi_logs.imitation.kernels"
MARKERS = "tpi_logs.vision.blobs"
WARM = "import tpi_logs.imitation.fast, tpi_logs.compiled as c; c.ready(wait=True); print('warm')"
"""The planner's kernels warmed up (in compiled's background thread)."""
FIRST_CALL = (
    "import numpy as np; from tpi_logs.vision.markers import detect_markers; "
    "detect_markers(np.zeros((240, 320, 3), np.uint8), compiled=True); print('warm')"
)
"""A deferred kernel's first call (the marker kernel's, with no warm-up)."""


def _waits_for_a_lock(pid: int, within: float = 120.0) -> bool:
    """Whether a thread of the process is seen blocked in flock within ``within`` s (Linux)."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        for task in Path(f"/proc/{pid}/task").iterdir():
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


def _waiting(warming: subprocess.Popen[str]) -> None:
    """Assert that ``warming`` is seen blocked on a lock, neither compiling nor done."""
    try:
        assert _waits_for_a_lock(warming.pid)
        assert warming.poll() is None
    except BaseException:
        warming.kill()
        raise


def _warm(warming: subprocess.Popen[str], timeout: float = 600) -> None:
    """Assert that ``warming`` ends within ``timeout`` s, having loaded its kernels."""
    try:
        out, _ = warming.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        warming.kill()
        raise
    assert warming.returncode == 0 and out.strip() == "warm"


LINUX_WCHAN = pytest.mark.skipif(
    not Path("/proc/self/wchan").exists(), reason="needs Linux's /proc wchan"
)


@pytest.mark.slow
@LINUX_WCHAN
def test_the_planners_warm_up_waits_for_the_process_that_holds_its_compile_lock() -> None:
    with _hold(PLANNER):
        warming = _warming(WARM)
        _waiting(warming)
    _warm(warming)


@pytest.mark.slow
@LINUX_WCHAN
def test_a_kernels_first_call_waits_for_its_own_lock_and_not_for_another_modules() -> None:
    """The marker kernel's first call waits while its module's lock is held elsewhere, and
    finishes while the planner's kernels are still being compiled elsewhere (one process sees
    both: were it waiting for the planner's lock too, it would not end while that is held)."""
    with _hold(PLANNER):
        with _hold(MARKERS):
            warming = _warming(FIRST_CALL)
            _waiting(warming)
        _warm(warming, timeout=300)  # the planner's lock still held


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
