"""``lifetime.die_with_parent``: a worker whose parent died before it asked for the signal ends."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG")

# The command forks a worker and exits at once; the worker waits until it is orphaned (adopted:
# os.getppid() changes), then asks for the signal as a pool initializer would, too late.
FORK_AND_DIE = """
import os, sys, time
from tpi_logs.lifetime import die_with_parent
out = sys.argv[1]
parent = os.getpid()
if os.fork() == 0:
    while os.getppid() == parent:
        time.sleep(0.01)
    with open(out, "a") as f:
        f.write(f"asking {os.getpid()}\\n")
    die_with_parent()
    with open(out, "a") as f:
        f.write("survived\\n")
    os._exit(0)
os._exit(0)
"""


def _gone(pid: int) -> bool:
    try:
        return "State:\tZ" in Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return True


def test_a_worker_orphaned_before_it_asks_for_the_signal_exits(tmp_path: Path) -> None:
    out = tmp_path / "worker.txt"
    subprocess.run([sys.executable, "-c", FORK_AND_DIE, str(out)], check=True, timeout=60)
    deadline = time.monotonic() + 30
    while "asking" not in (out.read_text() if out.exists() else ""):
        assert time.monotonic() < deadline, "the worker never ran"
        time.sleep(0.05)
    pid = int(out.read_text().split()[1])
    while not _gone(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _gone(pid), "the orphaned worker lives on"
    assert "survived" not in out.read_text()


def test_a_worker_whose_parent_lives_keeps_running(tmp_path: Path) -> None:
    script = (
        "import os; from tpi_logs.lifetime import die_with_parent\n"
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    die_with_parent(); os._exit(7)\n"
        "print(os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]))\n"
    )
    command = [sys.executable, "-c", script]
    done = subprocess.run(command, capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "7", done.stderr
