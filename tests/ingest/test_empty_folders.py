"""``ingest`` on folders that hold no logs names them.

A folder of the wrong day's recordings, or one whose copy failed, gave "error: paths hold no
logs (.mcap, .bag or ROS 2 bag folders)", naming neither folder; the brief's rule is one line
naming the file and the problem.
"""

from __future__ import annotations

from pathlib import Path

from tests.commands import tpi


def test_an_empty_folder_is_named(tmp_path: Path) -> None:
    folder = tmp_path / "monday"
    folder.mkdir()
    (folder / "notes.txt").write_text("calibration at 9:00")
    store = tmp_path / "s.sqlite"
    ran = tpi("ingest", folder, "--store", store)
    assert ran.returncode == 1
    assert ran.stderr.splitlines() == [
        f"error: {folder}: holds no logs (.mcap, .bag or ROS 2 bag folders)"
    ]
    assert not store.exists()


def test_several_empty_folders_are_named_in_one_line(tmp_path: Path) -> None:
    folders = [tmp_path / "monday", tmp_path / "tuesday"]
    for folder in folders:
        folder.mkdir()
    ran = tpi("ingest", *folders, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 1
    assert ran.stderr.splitlines() == [
        f"error: {folders[0]}, {folders[1]}: hold no logs (.mcap, .bag or ROS 2 bag folders)"
    ]
