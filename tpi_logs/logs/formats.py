"""The log formats of the contract, how a channel's messages are defined and were published, one
stored message, one attachment."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from functools import cache
from typing import Any

from tpi_logs.logs.schemas import msgdef, ros1_msgdef, typestore


class LogFormat(StrEnum):
    """The log formats of the contract."""

    MCAP = "mcap"  # a single .mcap file, ROS 2 CDR messages, ros2msg schemas
    ROS2 = "ros2"  # a ROS 2 bag directory, sqlite3 storage
    ROS2_MCAP = "ros2-mcap"  # a ROS 2 bag directory, mcap storage
    ROS1 = "ros1"  # a ROS 1 .bag file

    @property
    def encoding(self) -> str:
        """How messages are serialised in this format: ``"cdr"`` or ``"ros1"``."""
        return "ros1" if self is LogFormat.ROS1 else "cdr"

    @property
    def is_folder(self) -> bool:
        """Whether a log of this format is a folder (a ROS 2 bag), not one file."""
        return self in (LogFormat.ROS2, LogFormat.ROS2_MCAP)


COMPRESSIONS: dict[LogFormat, tuple[str, ...]] = {
    LogFormat.MCAP: ("zstd", "lz4", "none"),
    LogFormat.ROS2: ("none", "zstd"),
    LogFormat.ROS2_MCAP: ("zstd", "none"),
    LogFormat.ROS1: ("lz4", "bz2", "none"),
}
"""Compressions each format can hold; the first is the default."""


@dataclass(frozen=True)
class Schema:
    """How one channel's messages are defined: what a copy needs to stay decodable."""

    msgtype: str  # e.g. "sensor_msgs/msg/Image"
    encoding: str  # "cdr" or "ros1"
    definition: str  # ros2msg, ros2idl or ros1msg text, dependencies included
    digest: str = ""  # ROS 2: RIHS01 hash (may be empty), ROS 1: md5sum
    schema_encoding: str = ""  # how ``definition`` is written; "": ros1msg or ros2msg
    data: bytes = b""  # the schema's own bytes, for a channel tpi-logs only copies (json, ...)

    @property
    def readable(self) -> bool:
        """Whether tpi-logs decodes these messages (CDR or ROS 1). Other MCAP channels (json,
        protobuf, flatbuffer, schemaless ones) are listed and copied byte for byte, never read."""
        return self.encoding in ("cdr", "ros1")

    @property
    def definition_encoding(self) -> str:
        """The MCAP schema encoding of ``definition``: ros2msg, ros2idl or ros1msg."""
        return self.schema_encoding or ("ros1msg" if self.encoding == "ros1" else "ros2msg")


@dataclass(frozen=True)
class Publishing:
    """How a channel's messages were published, beside their definition: what a copy keeps so a
    player publishes them alike (a latched ``/tf_static`` stays latched for late subscribers)."""

    qos: tuple[Any, ...] = ()  # ROS 2 bags: rosbags' ``Qos`` profiles the publishers offered
    callerid: str | None = None  # ROS 1 bags: the publishing node
    latching: int | None = None  # ROS 1 bags: 1 for a latched topic
    metadata: tuple[tuple[str, str], ...] = ()  # MCAP: the channel's own key/value metadata


@cache
def schema_for(msgtype: str, encoding: str) -> Schema:
    """The contract's own schema of ``msgtype`` in ``encoding`` (made once per type: the
    definition hash costs a millisecond)."""
    if encoding == "ros1":
        definition, md5 = ros1_msgdef(msgtype)
        return Schema(msgtype, encoding, definition, md5)
    return Schema(msgtype, encoding, msgdef(msgtype), typestore().hash_rihs01(msgtype))


@dataclass(frozen=True)
class Message:
    """One message as stored: raw bytes in ``schema.encoding``, decoded only on request."""

    topic: str
    msgtype: str
    stamp_ns: int  # log time
    raw: bytes
    schema: Schema
    publish_ns: int | None = None  # MCAP: when it was sent (None: the log time, as in bags)
    sequence: int = 0  # MCAP: the publisher's sequence number (0: none)


@dataclass(frozen=True)
class Attachment:
    """A file an MCAP log carries beside its messages (a calibration, notes), kept as it is."""

    name: str  # e.g. "camchain.yaml"
    media_type: str  # e.g. "application/yaml"; may be empty
    data: bytes
    create_time: int = 0  # ns; 0 when the writer did not know it
    log_time: int = 0  # ns
