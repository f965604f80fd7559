"""Finding logs under the named paths."""

from __future__ import annotations

import threading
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


def test_symlink_loops_end_and_each_log_is_found_once(tmp_path: Path) -> None:
    """Two loops (a folder linking to its parent, two folders linking to each other) and a
    second link to a log: every log once, under the first name it is reached by."""
    root = tmp_path / "logs"
    (root / "a").mkdir(parents=True)
    (root / "b").mkdir()
    (root / "a" / "one.mcap").write_bytes(b"")
    (root / "b" / "two.bag").write_bytes(b"")
    (root / "a" / "up").symlink_to(root, target_is_directory=True)
    (root / "a" / "to_b").symlink_to(root / "b", target_is_directory=True)
    (root / "b" / "to_a").symlink_to(root / "a", target_is_directory=True)
    (root / "b" / "again.mcap").symlink_to(root / "a" / "one.mcap")
    result: list[list[Path]] = []
    walk = threading.Thread(
        target=lambda: result.append(find_logs([root, root / "a" / "up" / "b"])), daemon=True
    )
    walk.start()
    walk.join(timeout=60)  # a walk that follows the loops never ends: fail, do not hang
    assert result, "find_logs did not end within 60 s"
    found = result[0]
    assert found == [root / "a" / "one.mcap", root / "a" / "to_b" / "two.bag"]
    assert len({p.resolve() for p in found}) == len(found)


def test_a_linked_bag_folder_outside_the_tree_is_read_once(tmp_path: Path) -> None:
    bag = tmp_path / "elsewhere" / "bag2"
    bag.mkdir(parents=True)
    (bag / "metadata.yaml").write_text("x")
    root = tmp_path / "logs"
    root.mkdir()
    (root / "link1").symlink_to(bag, target_is_directory=True)
    (root / "link2").symlink_to(bag, target_is_directory=True)
    assert find_logs([root]) == [root / "link1"]
