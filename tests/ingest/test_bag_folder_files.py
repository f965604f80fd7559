"""A file inside a ROS 2 bag folder given as the log: told to give the folder.

Tab completion lands on ``bag/bag.db3`` or ``bag/bag_0.mcap``. The ``.db3`` was "not a log:
neither MCAP, ROS 1 bag nor ROS 2 bag folder"; the ``.mcap`` of a bag recorded with message
compression (rosbag2 compresses each message) was read as a plain MCAP and failed "cannot
decode as tpi_msgs/msg/DemoInfo (Invalid or unsupported CDR encapsulation.)", and an
uncompressed one would have had its plan written into the bag folder. The bags are written by
rosbags' own writer (sqlite3, and mcap storage with zstd message compression).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as Bag2Writer

from tests.commands import tpi, tpi_process
from tests.foreign import SAMPLES, STEREO, rig_records, sample_records


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    source = sample_records(SAMPLES / "task_exp1_subj01.mcap")
    records = rig_records(source, STEREO)[:12]
    root = tmp_path_factory.mktemp("bags")
    out = {}
    for name, plugin, compressed in (
        ("sqlite3", StoragePlugin.SQLITE3, False),
        ("mcap", StoragePlugin.MCAP, True),
    ):
        writer = Bag2Writer(root / f"task_{name}", version=8, storage_plugin=plugin)
        if compressed:
            writer.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
        with writer:
            conns: dict[str, object] = {}
            for r in records:
                if r.topic not in conns:
                    conns[r.topic] = writer.add_connection(
                        r.topic, r.msgtype, typestore=source.store
                    )
                writer.write(conns[r.topic], r.log_ns, source.store.serialize_cdr(r.msg, r.msgtype))
        (inner,) = [p for p in (root / f"task_{name}").iterdir() if p.name != "metadata.yaml"]
        out[name] = inner
    return out


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
@pytest.mark.parametrize("command", ["info", "plan", "view"])
def test_a_bag_file_is_refused_naming_its_folder(bags, tmp_path, storage, command):
    inner = bags[storage]
    before = sorted(p.name for p in inner.parent.iterdir())
    args = {
        "info": ("info", inner),
        "plan": ("plan", "--task", inner, "--store", tmp_path / "s.sqlite"),
        "view": ("view", inner, "--save", tmp_path / "v.rrd"),
    }[command]
    ran = tpi(*args)
    assert ran.returncode == 1
    expected = f"{inner}: is a file of the ROS 2 bag {inner.parent}; give the bag folder instead"
    assert expected in ran.stdout + ran.stderr
    assert sorted(p.name for p in inner.parent.iterdir()) == before


def test_ingest_of_a_bag_file_is_one_line(bags, tmp_path):
    inner = bags["sqlite3"]
    ran = tpi_process("ingest", inner, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 1
    assert ran.stderr.strip() == (
        f"error: {inner}: is a file of the ROS 2 bag {inner.parent}; give the bag folder instead"
    )
