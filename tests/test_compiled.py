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


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/wchan").exists(), reason="needs Linux's /proc wchan")
@pytest.mark.parametrize(
    ("code", "module"), [(WARM, PLANNER), (FIRST_CALL, MARKERS)], ids=["warm-up", "first call"]
)
def test_compiling_waits_for_the_process_that_holds_the_compile_lock(code: str, module: str):
    with _hold(module):
        warming = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        try:
            assert _waits_for_a_lock(warming.pid)  # waiting: neither compiling nor done
            assert warming.poll() is None
        except BaseException:
            warming.kill()
            raise
    out, _ = warming.communicate(timeout=600)
    assert warming.returncode == 0 and out.strip() == "warm"


@pytest.mark.slow
def test_another_modules_kernels_do_not_wait_for_a_held_lock() -> None:
    """The planner's kernels being compiled elsewhere does not hold up the marker kernel."""
    with _hold(PLANNER):
        run = subprocess.run(
            [sys.executable, "-c", FIRST_CALL], capture_output=True, text=True, timeout=600
        )
    assert run.returncode == 0 and run.stdout.strip() == "warm", run.stderr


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
