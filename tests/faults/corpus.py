"""Builders of the corruption corpus: logs rewritten by mcap's and rosbags' own writers, and
the damage done to them (flipped bytes in place)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.rosbag2 import Writer as Bag2Writer

from tpi_logs.logs.read import LogReader, Message
from tpi_logs.logs.schemas import ros1_typestore, typestore

Transform = Callable[[Message], bytes | None]
"""A message's new raw (CDR) bytes; None drops it."""


def flip(path: Path, offset: int, count: int = 4) -> None:
    """Invert ``count`` bytes of ``path`` from ``offset`` on, in place."""
    with path.open("r+b") as f:
        f.seek(offset)
        data = bytearray(f.read(count))
        f.seek(offset)
        f.write(bytes(b ^ 0xFF for b in data))


def read_all(path: Path) -> int:
    """Stream every message of a log through our reader; the number of messages."""
    with LogReader(path) as reader:
        return sum(1 for _ in reader.messages())


def copy_mcap(
    src: Path,
    dst: Path,
    *,
    chunk_crcs: bool = True,
    data_crcs: bool = False,
    transform: Transform | None = None,
    **writer_options: Any,
) -> Path:
    """``src``'s messages rewritten by mcap's own writer, uncompressed chunks.

    ``transform`` gives each message's new CDR bytes, or None to drop it (default: unchanged);
    ``writer_options`` go to mcap's ``Writer`` as they are.
    """
    with LogReader(src) as reader, dst.open("wb") as f:
        writer = McapWriter(
            f,
            compression=CompressionType.NONE,
            chunk_size=256 * 1024,
            enable_crcs=chunk_crcs,
            enable_data_crcs=data_crcs,
            **writer_options,
        )
        writer.start(profile="ros2", library="test-corpus")
        channels: dict[str, int] = {}
        for message in reader.messages():
            if message.topic not in channels:
                schema = writer.register_schema(
                    message.msgtype, "ros2msg", message.schema.definition.encode()
                )
                channels[message.topic] = writer.register_channel(message.topic, "cdr", schema)
            raw = transform(message) if transform is not None else message.raw
            if raw is None:
                continue
            writer.add_message(channels[message.topic], message.stamp_ns, raw, message.stamp_ns)
        writer.finish()
    return dst


def copy_bag(src: Path, dst: Path, fmt: str) -> Path:
    """``src``'s messages rewritten by rosbags' ROS 2 (sqlite3) or ROS 1 writer, uncompressed."""
    writer: Bag1Writer | Bag2Writer
    if fmt == "ros2":
        writer, types = Bag2Writer(dst, version=9), typestore()
    else:
        writer, types = Bag1Writer(dst), ros1_typestore()
    writer.open()
    connections = {}
    with LogReader(src) as reader:
        for message in reader.messages():
            if message.topic not in connections:
                connections[message.topic] = writer.add_connection(
                    message.topic, message.msgtype, typestore=types
                )
            raw = message.raw
            if fmt == "ros1":
                raw = typestore().cdr_to_ros1(raw, message.msgtype)
            writer.write(connections[message.topic], message.stamp_ns, raw)
    writer.close()
    return dst


def chunk_ranges(path: Path) -> list[tuple[int, int]]:
    """``(start, end)`` file offsets of every chunk record of an MCAP file."""
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return [
        (c.chunk_start_offset, c.chunk_start_offset + c.chunk_length) for c in summary.chunk_indexes
    ]
