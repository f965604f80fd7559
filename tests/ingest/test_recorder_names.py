"""Logs under the names real recorders leave: an unfinished ``.bag.active``, upper-case suffixes.

``rosbag record`` writes ``NAME.bag.active`` and only indexes and renames it when it closes; a
crash leaves it so. Folder ingest skipped it without a word, and a bag cut before its index was
refused as "Bag index looks damaged: ('Header could not be read from file.',)". The bag here is
written by rosbags' own ROS 1 writer and then "crashed": its header's index position zeroed and
the file cut where the index began, which is what rosbag leaves.
"""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from tests.commands import tpi, tpi_process
from tests.foreign import SAMPLES, STEREO, build, sample_records
from tpi_logs.ingest.paths import find_logs

REINDEX = "`rosbag reindex` rebuilds the index"


def crashed(bag: Path) -> Path:
    """``bag`` as a recording killed before it closed: no index, header index_pos 0."""
    data = bytearray(bag.read_bytes())
    at = data.index(b"index_pos=") + len(b"index_pos=")
    (index_pos,) = struct.unpack_from("<Q", data, at)
    struct.pack_into("<Q", data, at, 0)
    out = bag.with_name(bag.name + ".active")
    out.write_bytes(bytes(data[:index_pos]))
    bag.unlink()
    return out


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    source = sample_records(SAMPLES / "exp1_subj01.mcap")
    source.records = source.records[:40]
    root = tmp_path_factory.mktemp("recordings")
    crashed(build(root / "demo.bag", source, STEREO, "ros1"))
    (root / "notes.txt").write_text("notes")
    return root


def test_folder_ingest_names_an_unfinished_bag_and_how_to_repair_it(folder: Path, tmp_path):
    before = (folder / "demo.bag.active").read_bytes()
    ran = tpi_process("ingest", folder, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 1
    assert "Traceback" not in ran.stderr
    (failed,) = [t for t in ran.stdout.splitlines() if t.startswith("failed:")]
    assert f"{folder / 'demo.bag.active'}: corrupt or truncated ros1 log" in failed
    assert REINDEX in failed
    assert (folder / "demo.bag.active").read_bytes() == before  # never repaired in place


def test_info_on_the_unfinished_bag_says_the_same(folder: Path) -> None:
    ran = tpi("info", folder / "demo.bag.active")
    assert ran.returncode == 1
    assert REINDEX in ran.stdout + ran.stderr


def test_upper_case_log_suffixes_are_logs(tmp_path: Path) -> None:
    for name in ("A.MCAP", "b.Bag", "c.bag.active", "d.txt", ".e.mcap", "f.mcap.bak"):
        (tmp_path / name).write_bytes(b"")
    assert [p.name for p in find_logs([tmp_path])] == ["A.MCAP", "b.Bag", "c.bag.active"]
    assert find_logs([tmp_path / "A.MCAP"]) == [tmp_path / "A.MCAP"]


def test_a_ros2_bag_left_without_metadata_is_named_with_its_repair(tmp_path: Path) -> None:
    """``ros2 bag record`` writes metadata.yaml when it stops; killed, it leaves only the .db3,
    which folder ingest skipped without a word ("paths hold no logs")."""
    source = sample_records(SAMPLES / "exp1_subj01.mcap")
    source.records = source.records[:12]
    bag = build(tmp_path / "recordings" / "rec", source, STEREO, "ros2")
    (bag / "metadata.yaml").unlink()
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    ran = tpi("ingest", tmp_path / "recordings", "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 1
    (failed,) = [t for t in ran.stdout.splitlines() if t.startswith("failed:")]
    assert failed == (
        f"failed: {bag}: a ROS 2 bag without metadata.yaml: a recording that did not finish; "
        "`ros2 bag reindex` writes it"
    )
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
