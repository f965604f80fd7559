"""``tpi-logs view`` as a user runs it, on real files."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.commands import tpi as run_tpi
from tests.commands import tpi_process
from tests.factories import reach_template
from tests.viewer.viewer_samples import read_rrd, write_scene_log
from tpi_logs.store import TemplateStore

pytestmark = pytest.mark.slow  # end-to-end: whole commands
NO_DISPLAY = ("DISPLAY", "WAYLAND_DISPLAY")


def tpi(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``tpi-logs ARGS`` without a display, at home in ``tmp_path``."""
    return run_tpi(*args, cwd=tmp_path, env=_home(tmp_path), unset=NO_DISPLAY)


def process_env(tmp_path: Path) -> dict[str, str]:
    """The environment of a ``tpi-logs`` process without a display, at home in ``tmp_path``."""
    return {k: v for k, v in os.environ.items() if k not in NO_DISPLAY} | _home(tmp_path)


def _home(tmp_path: Path) -> dict[str, str]:
    return dict(
        RERUN_ANALYTICS="false",
        XDG_CONFIG_HOME=str(tmp_path / "config"),
        XDG_DATA_HOME=str(tmp_path / "data"),
        HOME=str(tmp_path),
        TMPDIR=str(tmp_path),
    )


def test_view_log_save_in_the_program_loads_no_numba(tmp_path: Path) -> None:
    """``view --save`` of a short log, as the program: the recording holds its frames and the
    blueprint. Its markers are found by the kernel's numpy twin: numba's import and the kernel's
    loading (or, on a cold cache, compiling) would cost more than a few frames
    (``-X importtime`` lists every module imported)."""
    log = write_scene_log(tmp_path / "s.mcap", frames=3, compressed=True)
    result = tpi_process(
        "view", log, "--save", tmp_path / "out.rrd", cwd=tmp_path,
        env={**process_env(tmp_path), "PYTHONPROFILEIMPORTTIME": "1"},
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "left 3 frames" in result.stdout
    rec = read_rrd(tmp_path / "out.rrd")
    assert rec.frames("/world/rig/left/image") == [0, 1, 2]
    assert "/viewport" in rec.blueprint_entities
    loaded = {line.rsplit("|", 1)[-1].strip() for line in result.stderr.splitlines()}
    assert "tpi_logs.vision.blobs" in loaded  # the markers were looked for
    assert not {m for m in loaded if m.split(".")[0] == "numba"}
    assert "mcap.writer" not in loaded  # nor mcap's writer (tpi_logs.logs imports on first use)


def test_view_template_from_store(tmp_path: Path) -> None:
    template = reach_template(steps=5)
    with TemplateStore(tmp_path / "store.sqlite") as store:
        added = store.add(template)
    out = tmp_path / "t.rrd"
    result = tpi(
        tmp_path,
        "view",
        "--template",
        added.id,
        "--store",
        str(tmp_path / "store.sqlite"),
        "--save",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    rec = read_rrd(out)
    assert rec.frames("/template/left/step", "stamp") == template.stamps.tolist()
    assert rec.entities["/world/rig/left"].static


def test_without_display_or_save_says_so(tmp_path: Path) -> None:
    log = write_scene_log(tmp_path / "s.mcap", frames=1, cameras=False)
    result = tpi(tmp_path, "view", str(log))
    assert result.returncode == 1
    assert result.stderr.strip().count("\n") == 0
    assert "--save" in result.stderr and "DISPLAY" in result.stderr


def test_nothing_to_view_and_bad_log(tmp_path: Path) -> None:
    assert "nothing to view" in tpi(tmp_path, "view").stderr
    (tmp_path / "x.mcap").write_bytes(b"junk")
    result = tpi(tmp_path, "view", "x.mcap", "--save", "x.rrd")
    assert result.returncode == 1 and "x.mcap" in result.stderr
    assert not (tmp_path / "x.rrd").exists()


def _listening(port: int) -> list[str]:
    """IPv4/IPv6 addresses listening on TCP ``port``, from the kernel's socket tables."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.rsplit(":", 1)
            if state == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                raw = bytes.fromhex(address)
                if len(raw) == 4:
                    found.append(socket.inet_ntop(socket.AF_INET, raw[::-1]))
                else:  # four little-endian 32-bit words
                    words = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
                    found.append(socket.inet_ntop(socket.AF_INET6, words))
    return found


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_serve_binds_to_localhost(tmp_path: Path) -> None:
    log = write_scene_log(tmp_path / "s.mcap", frames=2)
    grpc, web = _free_port(), _free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tpi_logs",
            "view",
            str(log),
            "--serve",
            "--port",
            str(grpc),
            "--web-port",
            str(web),
        ],
        env=process_env(tmp_path),
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", web), timeout=0.5).close()
                break
            except OSError:
                time.sleep(0.2)
        else:
            raise AssertionError("web viewer never listened")
        assert _listening(web) == ["127.0.0.1"]
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    # stopping the command stops the rerun server and removes its temporary recording
    assert _listening(web) == []
    assert not list(tmp_path.glob("tpi-logs-view-*"))
