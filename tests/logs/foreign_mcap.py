"""MCAP files as other tools write them, built from sample logs with mcap's and rosbags' own
readers and writers (never tpi-logs'): streaming without a summary, ros1-encoded, ros2idl."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import IndexType, Writer
from rosbags.rosbag1 import Reader as Bag1Reader

SEPARATOR = "=" * 80

COMPRESSED_IMAGE_IDL = "\n".join(
    [
        SEPARATOR,
        "IDL: sensor_msgs/msg/CompressedImage",
        "module sensor_msgs {",
        "  module msg {",
        "    struct CompressedImage {",
        "      std_msgs::msg::Header header;",
        "      string format;",
        "      sequence<uint8> data;",
        "    };",
        "  };",
        "};",
        SEPARATOR,
        "IDL: std_msgs/msg/Header",
        "module std_msgs {",
        "  module msg {",
        "    struct Header {",
        "      builtin_interfaces::msg::Time stamp;",
        "      string frame_id;",
        "    };",
        "  };",
        "};",
        SEPARATOR,
        "IDL: builtin_interfaces/msg/Time",
        "module builtin_interfaces {",
        "  module msg {",
        "    struct Time {",
        "      int32 sec;",
        "      uint32 nanosec;",
        "    };",
        "  };",
        "};",
        "",
    ]
)
"""``sensor_msgs/msg/CompressedImage`` as the ros2idl schema a ROS 2 IDL-based recorder writes."""


def _copy(src: Path, dst: Path, writer: Writer, idl: dict[str, str] | None = None) -> Path:
    """Every message and metadata record of ``src`` into ``writer`` (started here, finished)."""
    idl = idl or {}
    writer.start(profile="ros2", library="tests (mcap writer)")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    with src.open("rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.id not in channels:
                if schema.id not in schemas:
                    encoding, data = "ros2msg", schema.data
                    if schema.name in idl:
                        encoding, data = "ros2idl", idl[schema.name].encode()
                    schemas[schema.id] = writer.register_schema(schema.name, encoding, data)
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id]
                )
            writer.add_message(
                channels[channel.id], message.log_time, message.data, message.publish_time
            )
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
    writer.finish()
    return dst


def mcap_without_summary(src: Path, dst: Path) -> Path:
    """``src`` rewritten as a streaming recorder does: chunked, no index, no summary section."""
    with dst.open("wb") as out:
        writer = Writer(
            out,
            index_types=IndexType.NONE,
            repeat_channels=False,
            repeat_schemas=False,
            use_statistics=False,
            use_summary_offsets=False,
        )
        return _copy(src, dst, writer)


def mcap_ros2idl(src: Path, dst: Path, idl: dict[str, str] | None = None) -> Path:
    """``src`` with the schemas named in ``idl`` (default: CompressedImage) given as ros2idl."""
    with dst.open("wb") as out:
        idl = {"sensor_msgs/msg/CompressedImage": COMPRESSED_IMAGE_IDL} if idl is None else idl
        return _copy(src, dst, Writer(out), idl)


def mcap_ros1(bag: Path, dst: Path) -> Path:
    """A ROS 1 bag's messages (ROS 1 bytes, ros1msg definitions) in an MCAP file (ros1 profile)."""
    with dst.open("wb") as out, Bag1Reader(bag) as reader:
        writer = Writer(out)
        writer.start(profile="ros1", library="tests (mcap writer)")
        channels: dict[str, int] = {}
        for conn in reader.connections:
            name = conn.msgtype.replace("/msg/", "/")  # ROS 1 spells types pkg/Name
            schema = writer.register_schema(name, "ros1msg", conn.msgdef.data.encode())
            channels[conn.topic] = writer.register_channel(
                conn.topic, "ros1", schema, {"md5sum": conn.digest}
            )
        for conn, stamp, raw in reader.messages():
            writer.add_message(channels[conn.topic], stamp, bytes(raw), stamp)
        writer.finish()
    return dst
