"""A full disk: every command stops with one line, leaves no partial output and a consistent store.

The disk is a real, small tmpfs mounted for the test (root on Linux; skipped with a message
elsewhere). The commands run through the console entry point in this process (``tests.commands
.tpi``); ``view --save`` runs in a subprocess, which must end in bounded time: rerun's own file
sink hangs on a full disk, which is why recordings are written by Python.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests import commands
from tests.conftest import SampleLogs
from tests.viewer.viewer_samples import write_scene_log
from tpi_logs.errors import StoreError
from tpi_logs.store import TemplateStore

pytestmark = pytest.mark.slow


class SmallDisk:
    """A mounted tmpfs of ``size`` bytes; ``fill`` leaves only ``free`` bytes of it."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fill(self, free: int = 0) -> None:
        stat = os.statvfs(self.path)
        left = stat.f_bavail * stat.f_frsize - free
        with open(self.path / "filler", "wb") as f:
            while left > 0:
                try:
                    f.write(b"\0" * min(left, 1 << 16))
                except OSError:
                    break
                left -= 1 << 16


@pytest.fixture
def small_disk(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[SmallDisk]:
    size = getattr(request, "param", 256 * 1024)
    mount = tmp_path / "disk"
    mount.mkdir()
    if not sys.platform.startswith("linux") or os.geteuid() != 0:
        pytest.skip("full-disk tests mount a small tmpfs: they need root on Linux")
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mount)],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip()})")
    try:
        yield SmallDisk(mount)
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def tpi(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``tpi-logs ARGS`` in this process, at home in ``cwd`` (no default store of the user's)."""
    return commands.tpi(*args, cwd=cwd, env={"HOME": str(cwd)})


def tpi_process(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``tpi-logs ARGS`` in a subprocess that must end within 5 minutes (a hung sink fails)."""
    return subprocess.run(
        [sys.executable, "-m", "tpi_logs", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env={**os.environ, "RERUN_ANALYTICS": "false", "HOME": str(cwd)},
    )


def one_line_error(result: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert result.returncode != 0, result.stdout
    assert "Traceback" not in result.stderr, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, result.stderr
    for needle in needles:
        assert needle in lines[0], result.stderr


def only(disk: SmallDisk, *names: str) -> list[str]:
    return sorted(p.name for p in disk.path.iterdir() if p.name not in ("filler", *names))


def test_view_save_on_a_full_disk_is_refused_not_truncated(
    small_disk: SmallDisk, tmp_path: Path
) -> None:
    log = write_scene_log(tmp_path / "s.mcap", frames=8, compressed=False)
    out = small_disk.path / "v.rrd"
    result = tpi_process("view", str(log), "--save", str(out), cwd=tmp_path)
    one_line_error(result, str(out), "No space left on device")
    assert "wrote" not in result.stdout
    assert only(small_disk) == []  # neither the file nor its temporary


def test_plan_out_on_a_full_disk_leaves_nothing(
    small_disk: SmallDisk, sample_logs: SampleLogs, tmp_path: Path
) -> None:
    store = sample_logs.store(tmp_path / "store.sqlite", [(1, 1)])
    task = sample_logs.log(1, 2, task=True)
    out = small_disk.path / "p.mcap"
    args = ["plan", "--task", str(task), "--store", str(store), "--out", str(out)]
    result = tpi(*args, cwd=tmp_path)
    one_line_error(result, str(out), "No space left on device")
    assert only(small_disk) == []


@pytest.mark.parametrize("small_disk", [640 * 1024], indirect=True)
def test_ingest_onto_a_full_disk_stops_with_one_line_and_a_consistent_store(
    small_disk: SmallDisk, sample_logs: SampleLogs, tmp_path: Path
) -> None:
    logs = sample_logs.folder("full-disk", [(e, s) for e in (1, 2, 3, 4) for s in (1, 2)])
    store = small_disk.path / "templates.sqlite"
    result = tpi("ingest", str(logs), "--store", str(store), cwd=tmp_path)
    one_line_error(result, str(store), "disk is full", "not tried")
    assert "failed" not in result.stdout  # no log is blamed for the disk
    with sqlite3.connect(store) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    with TemplateStore(store, create=False) as opened:
        stored = opened.load_all()  # every committed template reads back whole
    assert 0 < len(stored) < 8
    assert [p for p in only(small_disk, "templates.sqlite") if "tpi-tmp" in p] == []


@pytest.mark.parametrize("small_disk", [8 << 20], indirect=True)
def test_templates_rm_on_a_full_disk_keeps_the_store(
    small_disk: SmallDisk, sample_logs: SampleLogs, tmp_path: Path
) -> None:
    store = small_disk.path / "templates.sqlite"
    shutil.copyfile(sample_logs.store(tmp_path / "s.sqlite", [(1, 1), (2, 1)]), store)
    with TemplateStore(store, create=False) as opened:
        ids = [s.id for s in opened.summaries()]
    small_disk.fill(free=0)
    result = tpi("templates", "rm", "--all", "--yes", "--store", str(store), cwd=tmp_path)
    (small_disk.path / "filler").unlink()  # room to open the store again and check it
    with TemplateStore(store, create=False) as opened:
        left = [s.id for s in opened.summaries()]
    if result.returncode == 0:  # SQLite found the room: then all are gone
        assert left == []
    else:
        one_line_error(result, str(store))
        assert left == ids  # all or none


def test_creating_a_store_on_a_full_disk_is_one_line(
    small_disk: SmallDisk, sample_logs: SampleLogs, tmp_path: Path
) -> None:
    small_disk.fill(free=0)
    store = small_disk.path / "new.sqlite"
    result = tpi("ingest", str(sample_logs.log(1, 1)), "--store", str(store), cwd=tmp_path)
    one_line_error(result, str(store), "cannot create the store")
    with pytest.raises(StoreError, match="cannot create the store"):
        TemplateStore(store)
    assert only(small_disk) == []


@pytest.mark.parametrize("small_disk", [48 * 1024], indirect=True)
def test_evaluate_out_on_a_full_disk_leaves_nothing(
    small_disk: SmallDisk, sample_logs: SampleLogs, tmp_path: Path
) -> None:
    store = sample_logs.store(tmp_path / "s.sqlite", [(1, 1), (5, 1)])
    out = small_disk.path / "ev"
    args = ["evaluate", "--store", str(store), "--out", str(out), "--workers", "1"]
    result = tpi(*args, "--no-baseline", cwd=tmp_path)
    one_line_error(result, str(out), "No space left on device")
    assert only(small_disk) == []
