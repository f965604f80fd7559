"""``view --serve`` of a real planned log, opened by a real headless Chromium at the printed URL.

The web viewer draws into a canvas, so the test asks the viewer itself what it loaded: the page's
``WebHandle.viewer_state()`` (rerun 0.41's Viewer Control state) names the active recording
(application ``tpi-logs``) and the blueprint's panels. Skips where no Chromium is installed.
"""

from __future__ import annotations

import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests.viewer.browser import Browser, find_chromium
from tests.viewer.test_view_cli import process_env
from tpi_logs.planning import run_plan

CHROMIUM = find_chromium()
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="no Chromium on PATH (apt-get install chromium, or set $TPI_LOGS_CHROMIUM): "
        "the web-viewer test needs a real headless browser",
    ),
]
STATE = "(() => window._handle ? Array.from(window._handle.viewer_state()) : null)()"
"""The viewer's state as bytes (a protobuf: recording URIs, views with their names)."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def planned(sample_logs, tmp_path_factory: pytest.TempPathFactory) -> Path:  # type: ignore[no-untyped-def]
    """A small planned log: the experiment-5 task of subject 2 from subject 1's template."""
    root = tmp_path_factory.mktemp("web")
    store = sample_logs.store(root / "store.sqlite", [(5, 1)])
    task = sample_logs.log(5, 2, task=True)
    return run_plan(task, store, out_path=root / "task.planned.mcap").out_path


def _served_url(proc: subprocess.Popen, timeout: float) -> str:
    """The first ``http://…`` the command prints on stderr, once it printed one."""
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        found = re.search(r"http://\S+", "".join(lines))
        if found:
            return found.group(0)
        time.sleep(0.2)
    raise AssertionError(f"view --serve printed no URL: {''.join(lines)!r}")


def test_the_printed_url_opens_the_planned_recording(planned: Path, tmp_path: Path) -> None:
    grpc, web = _free_port(), _free_port()
    command = [sys.executable, "-m", "tpi_logs", "view", "--serve", str(planned)]
    command += ["--port", str(grpc), "--web-port", str(web)]
    proc = subprocess.Popen(
        command, env=process_env(tmp_path), cwd=tmp_path, stderr=subprocess.PIPE, text=True
    )
    try:
        url = _served_url(proc, timeout=120)
        assert url.startswith(f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F")
        assert url.endswith(f"%3A{grpc}%2Fproxy")
        with Browser(CHROMIUM) as browser:
            browser.open(url)
            loaded = browser.wait_for(
                f"(() => {{ const s = {STATE}; return s && "
                "new TextDecoder().decode(new Uint8Array(s)).includes('legend') ? s : null; })()",
                timeout=240,
            )
            assert loaded, "the web viewer never loaded the recording (no panel 'legend')"
            state = bytes(loaded)
            browser.screenshot(tmp_path / "viewer.png")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    # the recording of the tpi-logs application is open, with the blueprint's panels
    assert b"app_id=tpi-logs" in state
    for title in (b"left camera", b"right camera", b"3-D", b"legend", b"plan", b"log"):
        assert title in state, title
    assert b"/world/rig/left" in state and b"/world/rig/right" in state
    assert b"welcome" not in state.lower()
    assert (tmp_path / "viewer.png").stat().st_size > 10_000  # a rendered page, not a blank one
