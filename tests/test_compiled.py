"""``compiled``: one process at a time compiles the kernels; the others wait, then load them."""

from __future__ import annotations

import fcntl
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tpi_logs.compiled import lock_path

WARM = "import tpi_logs.imitation.fast, tpi_logs.compiled as c; c.ready(wait=True); print('warm')"


@pytest.mark.slow
def test_warming_up_waits_for_the_process_that_holds_the_compile_lock() -> None:
    lock_path().parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path(), "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # as a process compiling the kernels does
        warming = subprocess.Popen([sys.executable, "-c", WARM], stdout=subprocess.PIPE, text=True)
        try:
            time.sleep(3)  # loading cached kernels takes about a second, compiling far longer
            assert warming.poll() is None  # waiting: neither compiling nor done
        finally:
            fcntl.flock(held, fcntl.LOCK_UN)
    out, _ = warming.communicate(timeout=600)
    assert warming.returncode == 0 and out.strip() == "warm"


def test_the_lock_lives_in_numbas_cache_folder_when_one_is_set(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert lock_path().parent == tmp_path
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert lock_path().parent != tmp_path
