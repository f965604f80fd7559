"""``view --serve``: the URL appears only once the server listens, a taken port is refused, and a
``kill -9`` of the command takes its rerun server down (issue 10, rows 13 and "also unclear")."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.faults.test_kill import assert_no_orphans
from tests.viewer.viewer_samples import write_scene_log

pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _accepts(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
        return True
    except OSError:
        return False


def _serve(log: Path, tmp_path: Path, grpc: int, web: int, token: str) -> subprocess.Popen[str]:
    args = ["view", str(log), "--serve", "--port", str(grpc), "--web-port", str(web)]
    return subprocess.Popen(
        [sys.executable, "-m", "tpi_logs", *args],
        cwd=tmp_path,
        env={**os.environ, "RERUN_ANALYTICS": "false", "TPI_LOGS_FAULT_TOKEN": token},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_url_only_once_listening_and_kill_9_stops_the_server(tmp_path: Path) -> None:
    log = write_scene_log(tmp_path / "s.mcap", frames=2)
    grpc, web = _free_port(), _free_port()
    token = f"serve-{os.getpid()}"
    proc = _serve(log, tmp_path, grpc, web, token)
    try:
        assert proc.stderr is not None
        line = ""
        while "http://" not in line:  # rerun's own banner may come first
            line = proc.stderr.readline()
            assert line or proc.poll() is None, "the command ended without a URL"
        assert f"http://127.0.0.1:{web}" in line, line
        assert _accepts(web)  # printed only once the server was up
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert_no_orphans(token, within=10)
    deadline = time.monotonic() + 10
    while _accepts(web) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _accepts(web)


def test_a_taken_port_is_refused_in_one_line(tmp_path: Path) -> None:
    log = write_scene_log(tmp_path / "s.mcap", frames=1)
    with socket.socket() as other:
        other.bind(("127.0.0.1", 0))
        other.listen()
        taken = other.getsockname()[1]
        proc = _serve(log, tmp_path, _free_port(), taken, f"taken-{os.getpid()}")
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1
    assert "Traceback" not in err and err.strip().count("\n") == 0, err
    assert f"127.0.0.1:{taken}" in err and "--web-port" in err
    assert "http://" not in err
