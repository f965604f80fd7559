"""``compiled``: one process at a time compiles the kernels; the others wait, then load them."""

from __future__ import annotations

import contextlib
import fcntl
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tpi_logs.compiled import lock_path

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


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/wchan").exists(), reason="needs Linux's /proc wchan")
@pytest.mark.parametrize("code", [WARM, FIRST_CALL], ids=["warm-up", "first call"])
def test_compiling_waits_for_the_process_that_holds_the_compile_lock(code: str) -> None:
    lock_path().parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path(), "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # as a process compiling the kernels does
        warming = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        try:
            assert _waits_for_a_lock(warming.pid)  # waiting: neither compiling nor done
            assert warming.poll() is None
        finally:
            fcntl.flock(held, fcntl.LOCK_UN)
    out, _ = warming.communicate(timeout=600)
    assert warming.returncode == 0 and out.strip() == "warm"


def test_the_lock_is_reentrant_in_a_thread_and_held_against_other_threads() -> None:
    import threading

    from tpi_logs.compiled import compile_lock

    entered = threading.Event()
    with compile_lock(), compile_lock():  # a warm-up calling a kernel's first call
        def take() -> None:
            with compile_lock():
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
    assert lock_path().parent == tmp_path
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert lock_path().parent != tmp_path
