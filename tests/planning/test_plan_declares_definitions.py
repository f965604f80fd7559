"""The planned log declares every type's definition rightly, also where the task declared none.

A Humble recording (rosbag2 version 5) carries no message definitions, and rosbag2 writes an
empty MCAP schema for a type whose package the recorder lacks. The planned log must declare
the right definition of every type tpi-logs knows (checked here by a reader without our code:
rosbags' parser builds each type from the declared text alone, its RIHS01 hash must be the one
declared, and every message must deserialise with it), and none for a type it does not know (a
vendor's ``realsense2_camera_msgs/msg/Extrinsics``): not an empty one, which would read as a
message of no fields under another type's hash. The tasks are the committed sample task with a
vendor topic and ``/tf_static`` beside it, written by rosbags' writer (version 8, rewritten as
Humble's version 5: ``tests/bag_versions.py``) and by mcap's writer (empty schemas).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import Reader as Bag2Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tests.bag_versions import downgrade
from tests.commands import tpi
from tests.foreign import SAMPLES, Record, Source, first_frames, sample_records, write_log

EXTRINSICS = "realsense2_camera_msgs/msg/Extrinsics"
EXTRINSICS_MSG = "float32[9] rotation\nfloat32[3] translation\n"
TF = "tf2_msgs/msg/TFMessage"


@pytest.fixture(scope="module")
def task() -> tuple[Source, list[Record]]:
    """The sample task's first 10 frames, a vendor's Extrinsics and a /tf_static beside them."""
    source = first_frames(sample_records(SAMPLES / "task_exp5_subj02.mcap"), 10)
    store = source.store
    store.register(get_types_from_msg(EXTRINSICS_MSG, EXTRINSICS))
    types, t0 = store.types, source.records[0].log_ns
    extrinsics = types[EXTRINSICS](
        np.eye(3, dtype=np.float32).reshape(-1), np.array([0.015, 0.0, 0.0], np.float32)
    )
    header = types["std_msgs/msg/Header"](
        stamp=types["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="camera_link"
    )
    transform = types["geometry_msgs/msg/Transform"](
        translation=types["geometry_msgs/msg/Vector3"](0.0, -0.05, 0.0),
        rotation=types["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.0, 1.0),
    )
    tf = types[TF](
        [types["geometry_msgs/msg/TransformStamped"](header, "camera_infra2", transform)]
    )
    extra = [
        Record("/camera/extrinsics/depth_to_color", EXTRINSICS, t0, extrinsics),
        Record("/tf_static", TF, t0, tf),
    ]
    return source, extra + source.records


def check_declared(
    types_declared: dict[str, tuple[str, str | None]], raw: dict[str, list[bytes]]
) -> None:
    """Each type built from its declared text alone: the declared hash (None: the format has
    none), every message read."""
    for msgtype, (text, digest) in types_declared.items():
        if msgtype == EXTRINSICS:
            assert not text and not digest, "a type tpi-logs does not know declares none"
            store = get_typestore(Stores.ROS2_HUMBLE)  # the consumer's own package
            store.register(get_types_from_msg(EXTRINSICS_MSG, EXTRINSICS))
        else:
            assert text, msgtype
            store = get_typestore(Stores.EMPTY)
            store.register(get_types_from_msg(text, msgtype))
            assert digest is None or store.hash_rihs01(msgtype) == digest, msgtype
        for data in raw[msgtype]:
            store.deserialize_cdr(data, msgtype)


def test_a_humble_bag_s_plan_declares_each_type_s_definition_or_none(
    task: tuple[Source, list[Record]], store: Path, tmp_path: Path
) -> None:
    source, records = task
    bag = downgrade(write_log(tmp_path / "humble", records, "ros2", source.store), 5)
    with Bag2Reader(bag) as reader:  # the input as Humble wrote it: no definitions
        assert {c.msgdef.format for c in reader.connections} == {MessageDefinitionFormat.NONE}
    out = tmp_path / "planned"
    ran = tpi("plan", "--task", bag, "--store", store, "--out", out)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    declared: dict[str, tuple[str, str | None]] = {}
    raw: dict[str, list[bytes]] = {}
    with Bag2Reader(out) as reader:
        for conn in reader.connections:
            if conn.msgtype == EXTRINSICS:
                assert conn.msgdef.format is MessageDefinitionFormat.NONE
            declared[conn.msgtype] = (conn.msgdef.data, conn.digest)
        for conn, _, data in reader.messages():
            raw.setdefault(conn.msgtype, []).append(bytes(data))
    assert {EXTRINSICS, TF, "sensor_msgs/msg/CameraInfo"} <= set(declared)
    check_declared(declared, raw)


def test_an_empty_mcap_schema_of_a_known_type_is_planned_with_its_definition(
    task: tuple[Source, list[Record]], store: Path, tmp_path: Path
) -> None:
    """rosbag2's empty schema (no encoding, no text) for /tf_static and the vendor type."""
    source, records = task
    path = tmp_path / "task.mcap"
    with path.open("wb") as f:
        writer = McapWriter(f)
        writer.start(profile="ros2", library="tests (mcap writer)")
        channels: dict[str, int] = {}
        for r in records:
            if r.topic not in channels:
                if r.msgtype in (TF, EXTRINSICS):
                    schema = writer.register_schema(r.msgtype, "", b"")
                else:
                    text, _ = source.store.generate_msgdef(r.msgtype, ros_version=2)
                    schema = writer.register_schema(r.msgtype, "ros2msg", text.encode())
                channels[r.topic] = writer.register_channel(r.topic, "cdr", schema)
            data = bytes(source.store.serialize_cdr(r.msg, r.msgtype))
            writer.add_message(channels[r.topic], r.log_ns, data, r.log_ns)
        writer.finish()
    out = tmp_path / "planned.mcap"
    ran = tpi("plan", "--task", path, "--store", store, "--out", out)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    declared: dict[str, tuple[str, str | None]] = {}
    raw: dict[str, list[bytes]] = {}
    with out.open("rb") as f:
        for schema, _, message in make_reader(f).iter_messages():
            declared[schema.name] = (schema.data.decode(), None)  # MCAP declares no hash
            raw.setdefault(schema.name, []).append(bytes(message.data))
    assert declared[TF][0], "/tf_static's type is known: its definition is written"
    check_declared(declared, raw)
