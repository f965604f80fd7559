"""ROS 2 sqlite3 bags of every rosbag2 metadata version from 4 (Foxy) to 9 (Jazzy) are ingested.

Versions 8 and 9 are written by rosbags' writer; 4 to 7, which it does not write, are its version
8 bag rewritten as those rosbag2 releases wrote them (``tests/bag_versions.py``: no definitions
before 7, no per-file list before 5, no ``custom_data`` before 6, no type hashes before 7). Each
must give the template of the same recording as an MCAP file: one demonstration, one identity.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader as Bag2Reader
from rosbags.rosbag2 import Writer as Bag2Writer
from ruamel.yaml import YAML

from tests.bag_versions import downgrade
from tests.foreign import write_log
from tests.ingest.conftest import Short
from tpi_logs.ingest.build import read_log, template_of


def bag(path: Path, short: Short, version: int) -> Path:
    records, store = short.source.records, short.source.store
    if version == 9:
        with Bag2Writer(path, version=9) as writer:
            conns: dict[str, object] = {}
            for r in records:
                if r.topic not in conns:
                    conns[r.topic] = writer.add_connection(r.topic, r.msgtype, typestore=store)
                writer.write(conns[r.topic], r.log_ns, store.serialize_cdr(r.msg, r.msgtype))
        return path
    written = write_log(path, records, "ros2", store)  # rosbags' writer, version 8
    return written if version == 8 else downgrade(written, version)


@pytest.mark.parametrize("version", [4, 5, 6, 7, 8, 9])
def test_each_rosbag2_version_gives_the_mcap_s_template(version: int, short: Short, tmp_path):
    log = bag(tmp_path / f"v{version}", short, version)
    meta = YAML(typ="safe").load((log / "metadata.yaml").read_text(encoding="utf-8"))
    assert meta["rosbag2_bagfile_information"]["version"] == version
    with Bag2Reader(log) as reader:  # rosbags reads it as that version
        defined = {bool(c.msgdef.data) for c in reader.connections}
        assert defined == ({False} if version < 7 else {True})
    template, _ = template_of(read_log(log))
    assert template.provenance.content_hash == short.template.provenance.content_hash
    np.testing.assert_array_equal(template.path_3d, short.template.path_3d)
