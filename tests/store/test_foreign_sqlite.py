"""An SQLite file of another tool given as ``--store`` is refused and left byte for byte as it was.

The file is a ROS 2 bag's ``.db3`` written by rosbags' own writer (SQLite, tables of its own):
every command that opens the store refuses it in one line, and none of them, not even a
read-only ``templates list``, switches it to WAL mode or touches a byte of it first.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Bag2Writer
from rosbags.typesys import Stores, get_typestore

from tests.commands import tpi
from tests.foreign import SAMPLES


@pytest.fixture
def bag_db3(tmp_path: Path) -> Path:
    """The ``.db3`` of a small ROS 2 bag (rosbags' writer, sqlite3 storage)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    folder = tmp_path / "notes_ros2"
    with Bag2Writer(folder, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection("/note", "std_msgs/msg/String", typestore=store)
        for i in range(3):
            msg = store.types["std_msgs/msg/String"](data=f"note {i}")
            writer.write(conn, i + 1, store.serialize_cdr(msg, "std_msgs/msg/String"))
    (db3,) = folder.glob("*.db3")
    return db3


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize(
    "args",
    [
        ("templates", "list"),
        ("templates", "show", "abc123"),
        ("templates", "rm", "abc123", "--yes"),
        ("plan", "--task", SAMPLES / "task_exp1_subj01.mcap"),
        ("evaluate", "--out", "EVAL"),
    ],
    ids=["list", "show", "rm", "plan", "evaluate"],
)
def test_a_bag_db3_as_store_is_refused_unchanged(bag_db3: Path, args: tuple) -> None:
    before = _digest(bag_db3.parent)
    args = tuple(str(bag_db3.parent.parent / "eval") if a == "EVAL" else a for a in args)
    ran = tpi(*args, "--store", bag_db3)
    assert ran.returncode != 0
    lines = ran.stderr.strip().splitlines()
    assert lines == [f"error: {bag_db3}: an SQLite file, but not a tpi-logs store"], ran.stderr
    assert _digest(bag_db3.parent) == before  # no byte changed, no -wal/-shm left beside it
    assert not (bag_db3.parent.parent / "eval").exists()


def test_ingest_into_a_bag_db3_is_one_line_and_changes_nothing(bag_db3: Path) -> None:
    before = _digest(bag_db3.parent)
    ran = tpi("ingest", SAMPLES / "task_exp1_subj01.mcap", "--store", bag_db3)
    assert ran.returncode == 1  # an exception escaping the command would raise here
    assert ran.stderr.strip() == f"error: {bag_db3}: an SQLite file, but not a tpi-logs store"
    assert _digest(bag_db3.parent) == before
