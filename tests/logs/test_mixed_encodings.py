"""An MCAP that mixes ROS channels with others (json, protobuf, schemaless) is read, not refused.

MCAP holds any message encoding side by side; a recording that adds, say, JSON diagnostics or
a protobuf ``foxglove.Log`` beside its ROS 2 cameras was refused whole ("topic
/diagnostics: message encoding 'json' ... (readable: cdr ...)") by ``info``, ``ingest``,
``plan`` and ``view``. Those channels are now listed as not read and copied byte for byte
into the planned log, with their own schemas. The log is written by mcap's own writer: the
committed task scene and three foreign channels.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

import pytest
from mcap.reader import make_reader
from mcap.records import Message
from mcap.writer import CompressionType, Writer

from tests.commands import tpi
from tests.conftest import SampleLogs
from tests.foreign import SAMPLES, STEREO, build, sample_records
from tpi_logs.errors import LogError
from tpi_logs.logs.read import LogReader


def copied(src: BinaryIO, w: Writer) -> Iterator[Message]:
    """Copy every message of the MCAP ``src`` into ``w`` (its schemas and channels registered
    on first use), yielding each once it is written."""
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    for schema, channel, m in make_reader(src).iter_messages():
        if channel.id not in channels:
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            channels[channel.id] = w.register_channel(
                channel.topic, channel.message_encoding, schemas[schema.id]
            )
        w.add_message(channels[channel.id], m.log_time, m.data, m.publish_time)
        yield m


def mixed(src: Path, dst: Path, *, cdr_jsonschema: bool = False) -> Path:
    """``src`` with a json, a protobuf and a schemaless channel beside its own (or, with
    ``cdr_jsonschema``, a CDR channel whose schema is JSON Schema: not a ROS definition)."""
    with open(src, "rb") as f, open(dst, "wb") as out:
        w = Writer(out, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="mcap writer")
        diag = w.register_schema("diagnostics", "jsonschema", b'{"type": "object"}')
        log_schema = w.register_schema("foxglove.Log", "protobuf", b"\x0a\x03l.p")
        diag_encoding = "cdr" if cdr_jsonschema else "json"
        extra = {
            "/diagnostics": w.register_channel("/diagnostics", diag_encoding, diag),
            "/foxglove/log": w.register_channel("/foxglove/log", "protobuf", log_schema),
            "/raw": w.register_channel("/raw", "", 0),
        }
        for i, m in enumerate(copied(f, w)):
            if i % 10 == 0:
                w.add_message(
                    extra["/diagnostics"], m.log_time, json.dumps({"i": i}).encode(), m.log_time
                )
                w.add_message(extra["/foxglove/log"], m.log_time, bytes([8, i % 128]), m.log_time)
                w.add_message(extra["/raw"], m.log_time, b"\x00\x01", m.log_time)
        w.finish()
    return dst


def channels(path: Path) -> dict[str, tuple]:
    """topic → (message encoding, schema name, schema encoding, schema bytes, messages)."""
    out: dict[str, tuple] = {}
    with open(path, "rb") as f:
        for schema, channel, m in make_reader(f).iter_messages():
            if channel.topic.startswith("/tpi/plan"):
                continue
            key = (channel.message_encoding, *(
                (schema.name, schema.encoding, bytes(schema.data)) if schema else (None,) * 3
            ))  # fmt: skip
            out.setdefault(channel.topic, (key, []))[1].append((m.log_time, bytes(m.data)))
    return out


@pytest.fixture(scope="module")
def store(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sample_logs.store(tmp_path_factory.mktemp("store") / "t.sqlite", [(1, 1)])


def test_info_lists_the_foreign_channels_as_not_read(tmp_path: Path) -> None:
    log = mixed(SAMPLES / "task_exp1_subj01.mcap", tmp_path / "task.mcap")
    with LogReader(log) as reader:
        assert reader.topics["/diagnostics"].msgtype == "diagnostics (json, not read)"
        assert reader.topics["/foxglove/log"].msgtype == "foxglove.Log (protobuf, not read)"
        assert reader.topics["/raw"].msgtype == "no schema (no encoding, not read)"
        message = next(reader.messages(["/diagnostics"]))
        with pytest.raises(LogError, match="diagnostics \\(json, not read\\)"):
            reader.decode(message)
    ran = tpi("info", log)
    assert ran.returncode == 0, ran.stderr


def test_plan_copies_every_channel_as_it_came(store: Path, tmp_path: Path) -> None:
    log = mixed(SAMPLES / "task_exp1_subj01.mcap", tmp_path / "task.mcap")
    out = tmp_path / "task.planned.mcap"
    ran = tpi("plan", "--task", log, "--store", store, "--out", out)
    assert ran.returncode == 0, ran.stderr
    assert channels(out) == channels(log)


def test_a_cdr_channel_with_a_non_ros_schema_is_still_refused(tmp_path: Path) -> None:
    log = mixed(SAMPLES / "task_exp1_subj01.mcap", tmp_path / "bad.mcap", cdr_jsonschema=True)
    with pytest.raises(LogError, match="message encoding 'cdr' with 'jsonschema' schemas"):
        LogReader(log).__enter__()


def without_definition(src: Path, dst: Path) -> Path:
    """``src`` plus a channel of a type rosbag2 found no definition for: Jazzy's
    SequentialWriter then writes an empty schema (no encoding, no text), e.g. for actions or a
    vendor's messages (realsense2_camera_msgs/msg/Metadata) not installed where it recorded."""
    with open(src, "rb") as f, open(dst, "wb") as out:
        w = Writer(out, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="mcap writer")
        meta = w.register_channel(
            "/camera/color/metadata", "cdr", w.register_schema(METADATA, "", b"")
        )
        for m in copied(f, w):
            w.add_message(meta, m.log_time, b"\x00\x01\x00\x00\x02\x00\x00\x00a\x00", m.log_time)
        w.finish()
    return dst


METADATA = "realsense2_camera_msgs/msg/Metadata"


def test_a_type_recorded_without_its_definition_is_read_and_copied(store, tmp_path):
    log = without_definition(SAMPLES / "task_exp1_subj01.mcap", tmp_path / "task.mcap")
    with LogReader(log) as reader:
        assert reader.topics["/camera/color/metadata"].msgtype == METADATA
    out = tmp_path / "task.planned.mcap"
    ran = tpi("plan", "--task", log, "--store", store, "--out", out)
    assert ran.returncode == 0, ran.stderr
    assert channels(out) == channels(log)  # the empty schema stays empty


def test_a_sqlite3_bag_with_an_empty_definition_is_one_line_saying_why(tmp_path):
    """The same in a sqlite3 bag: rosbags (0.11) cannot open it at all; the refusal says why
    and what reads it, not "corrupt or truncated ros2 log ('')"."""
    source = sample_records(SAMPLES / "task_exp1_subj01.mcap")
    source.records = source.records[:12]
    bag = build(tmp_path / "task_ros2", source, STEREO, "ros2")
    (db3,) = bag.glob("*.db3")
    with sqlite3.connect(db3) as db:  # what rosbag2 stores for a type it found no definition of
        db.execute(
            "UPDATE message_definitions SET encoding = '', encoded_message_definition = '' "
            "WHERE topic_type = 'sensor_msgs/msg/CameraInfo'"
        )
    ran = tpi("info", bag)
    assert ran.returncode == 1
    assert ran.stderr.strip().splitlines() == [
        f"error: {bag}: a type was recorded without its message definition (rosbag2 leaves it "
        "empty where the recorder lacks the type's package), and rosbags cannot open such a "
        "sqlite3 bag; record with -s mcap, or convert the bag to mcap storage (ros2 bag convert)"
    ]
