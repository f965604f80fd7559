"""Finding logs under the named paths."""

from __future__ import annotations

from pathlib import Path

import pytest

from tpi_logs.errors import TpiError
from tpi_logs.ingest.paths import find_logs


def test_logs_are_found_recursively_and_bag_folders_count_once(tmp_path: Path) -> None:
    (tmp_path / "a" / "bag2").mkdir(parents=True)
    (tmp_path / "a" / "bag2" / "metadata.yaml").write_text("x")
    (tmp_path / "a" / "bag2" / "bag2_0.mcap").write_bytes(b"")
    (tmp_path / "a" / "one.mcap").write_bytes(b"")
    (tmp_path / "two.bag").write_bytes(b"")
    (tmp_path / "notes.txt").write_text("x")
    (tmp_path / ".hidden.mcap").write_bytes(b"")
    found = find_logs([tmp_path, tmp_path / "two.bag"])
    assert found == sorted(
        [tmp_path / "a" / "bag2", tmp_path / "a" / "one.mcap", tmp_path / "two.bag"]
    )


def test_missing_paths_and_non_logs_are_errors(tmp_path: Path) -> None:
    with pytest.raises(TpiError, match="no such file"):
        find_logs([tmp_path / "nope.mcap"])
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(TpiError, match="not a log"):
        find_logs([tmp_path / "notes.txt"])
