"""One streaming reader for every log format of the contract: MCAP, ROS 2 bags, ROS 1 bags.

Messages come out in log-time order as raw bytes with their channel's schema, so they can be
copied unchanged (:meth:`LogWriter.write_raw`) or decoded into the same ROS 2 shaped objects
whatever the format. Any problem with the file is a one-line :class:`LogError`.
"""

from __future__ import annotations

import contextlib
import errno
import heapq
import zlib
from array import array
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, TypeVar

import numpy as np
from mcap.reader import SeekingReader
from mcap.records import Attachment as McapAttachment
from mcap.records import Channel as McapChannel
from mcap.records import DataEnd
from mcap.records import Message as McapMessage
from mcap.records import Metadata as McapMetadata
from mcap.records import Schema as McapSchema
from mcap.stream_reader import CRCValidationError, StreamReader
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.serde import SerdeError

from tpi_logs.closing import Closing
from tpi_logs.errors import LogError
from tpi_logs.logs.formats import Attachment, LogFormat, Message, Publishing, Schema, schema_for
from tpi_logs.logs.schemas import msgdef, parse_definition, ros1_msgdef, ros1_typestore, typestore

if TYPE_CHECKING:  # imported where a bag is opened: an MCAP reader needs neither
    from rosbags.rosbag1 import Reader as Bag1Reader
    from rosbags.rosbag2 import Reader as Bag2Reader

T = TypeVar("T")

MCAP_MAGIC = b"\x89MCAP0\r\n"
BAG1_MAGIC = b"#ROSBAG V2.0\n"
_MCAP_FOOTER = 1 + 8 + 8 + 8 + 4  # opcode, length, summary start, summary offset start, crc
_MCAP_DATA_END = 1 + 8 + 4  # opcode, length, data section crc
_MCAP_DATA_END_OPCODE = 0x0F
_MCAP_FOOTER_OPCODE = 0x02
_CRC_BLOCK = 1 << 20

MAX_REORDER_BYTES = 1 << 30
"""Bytes of messages a summary-less MCAP out of log-time order may make the reader hold while it
sorts them (``LogReader.max_reorder_bytes``): beyond it the file is refused with the ``mcap``
commands that rewrite it in order, rather than held whole in memory."""

MCAP_ENCODINGS: dict[str, tuple[str, ...]] = {"cdr": ("ros2msg", "ros2idl"), "ros1": ("ros1msg",)}
"""MCAP message encodings ingest decodes, with the schema encodings each may come with."""


def _size(n: int) -> str:
    """``n`` bytes in MiB or GiB, three digits."""
    return f"{n / 2**30:.3g} GiB" if n >= 2**30 else f"{n / 2**20:.3g} MiB"


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a log: its message type and how many messages it holds."""

    name: str
    msgtype: str
    count: int


def _bag2_metadata(path: Path) -> dict[str, Any]:
    try:
        from ruamel.yaml import YAML  # lazily: only a ROS 2 bag has metadata.yaml

        data = YAML(typ="safe").load((path / "metadata.yaml").read_text(encoding="utf-8"))
        return dict(data["rosbag2_bagfile_information"])
    except FileNotFoundError:
        if any(path.glob("*.db3")):  # what `ros2 bag record` leaves when it is killed
            raise LogError(
                path,
                "a ROS 2 bag without metadata.yaml: a recording that did not finish; "
                "`ros2 bag reindex` writes it",
            ) from None
        raise LogError(path, "a folder without metadata.yaml is not a ROS 2 bag") from None
    except Exception as exc:
        raise LogError(path, f"unreadable ROS 2 bag metadata.yaml ({exc})") from None


def _fields(fields: Any) -> list[tuple[str, Any]]:
    """Field names (case-insensitive, as rosbags compares them) and types of a definition."""
    return [(name.lower(), desc) for name, desc in fields]


def _check_sqlite_size(bag: Path) -> None:
    """A truncated .db3 may still open; its header says how many pages it must have."""
    for db in sorted(bag.glob("*.db3")):
        with db.open("rb") as f:
            head = f.read(100)
        if len(head) < 100 or not head.startswith(b"SQLite format 3\0"):
            raise LogError(bag, f"{db.name} is not an SQLite database")
        page_size = int.from_bytes(head[16:18], "big")
        page_size = 65536 if page_size == 1 else page_size
        pages = int.from_bytes(head[28:32], "big")
        if head[24:28] == head[92:96] and db.stat().st_size < page_size * pages:
            raise LogError(
                bag, f"{db.name} is truncated ({db.stat().st_size} of {page_size * pages} bytes)"
            )


def _bag_publishing(ext: Any) -> Publishing:
    """A bag connection's ``Publishing``: ROS 2 QoS profiles, or ROS 1 caller id and latching."""
    if hasattr(ext, "offered_qos_profiles"):
        return Publishing(qos=tuple(ext.offered_qos_profiles))
    return Publishing(callerid=ext.callerid, latching=ext.latching)


def _crc32(f: IO[bytes], start: int, stop: int) -> int:
    """CRC-32 of the bytes ``[start, stop)`` of an open file, read in blocks."""
    f.seek(start)
    crc, left = 0, stop - start
    while left > 0:
        block = f.read(min(_CRC_BLOCK, left))
        if not block:
            break
        crc, left = zlib.crc32(block, crc), left - len(block)
    return crc


def _mcap_footer(f: IO[bytes]) -> tuple[int, int, int] | None:
    """``(file size, summary start, summary crc)`` from an MCAP file's footer; None if absent.

    A file without a well-formed footer is left to the MCAP reader to refuse.
    """
    size = f.seek(0, 2)
    if size < len(MCAP_MAGIC) * 2 + _MCAP_FOOTER:
        return None
    f.seek(size - len(MCAP_MAGIC) - _MCAP_FOOTER)
    footer = f.read(_MCAP_FOOTER + len(MCAP_MAGIC))
    if (
        footer[0] != _MCAP_FOOTER_OPCODE
        or int.from_bytes(footer[1:9], "little") != _MCAP_FOOTER - 9
        or footer[_MCAP_FOOTER:] != MCAP_MAGIC
    ):
        return None
    return size, int.from_bytes(footer[9:17], "little"), int.from_bytes(footer[25:29], "little")


def _crc_problem(exc: CRCValidationError) -> str:
    part = "data section" if isinstance(exc.record, DataEnd) else "chunk"
    return f"an MCAP {part} fails its CRC check (corrupt file)"


def check_mcap_summary(path: Path, f: IO[bytes]) -> None:
    """Refuse an MCAP file whose summary section fails its CRC (zero: the writer kept none).

    The summary's CRC covers the summary section and the footer up to the CRC field.
    """
    footer = _mcap_footer(f)
    if footer is None:
        return
    size, summary_start, summary_crc = footer
    if summary_crc and summary_start:
        stop = size - len(MCAP_MAGIC) - 4
        if not 0 < summary_start < stop or _crc32(f, summary_start, stop) != summary_crc:
            raise LogError(path, "the MCAP summary section fails its CRC check (corrupt file)")


def check_mcap_data(path: Path, f: IO[bytes]) -> None:
    """Refuse an MCAP file whose data section fails its CRC (zero: the writer kept none).

    The DataEnd record ends the data section, right before the summary (or the footer); its
    CRC covers every byte from the start of the file up to the DataEnd record.
    """
    footer = _mcap_footer(f)
    if footer is None:
        return
    size, summary_start, _ = footer
    end = summary_start or size - len(MCAP_MAGIC) - _MCAP_FOOTER
    data_end = end - _MCAP_DATA_END
    if data_end < len(MCAP_MAGIC):
        return
    f.seek(data_end)
    record = f.read(_MCAP_DATA_END)
    if record[0] != _MCAP_DATA_END_OPCODE or int.from_bytes(record[1:9], "little") != 4:
        return  # not where a plain DataEnd record would be: nothing to check against
    crc = int.from_bytes(record[9:13], "little")
    if crc and _crc32(f, 0, data_end) != crc:
        raise LogError(path, "the MCAP data section fails its CRC check (corrupt file)")


def detect_format(path: Path) -> LogFormat:
    """Which format ``path`` holds: by content (magic bytes, ROS 2 bag metadata), not by name."""
    path = Path(path)
    if path.is_dir():
        storage = _bag2_metadata(path).get("storage_identifier")
        formats = {"sqlite3": LogFormat.ROS2, "mcap": LogFormat.ROS2_MCAP}
        if storage not in formats:
            raise LogError(path, f"ROS 2 bag with unsupported storage {storage!r}")
        return formats[storage]
    if path.is_file() and (path.parent / "metadata.yaml").is_file():  # a ROS 2 bag's file
        raise LogError(
            path, f"is a file of the ROS 2 bag {path.parent}; give the bag folder instead"
        )
    try:
        with path.open("rb") as f:
            head = f.read(len(BAG1_MAGIC))
    except FileNotFoundError:
        raise LogError(path, "no such file or directory") from None
    except OSError as exc:
        raise LogError(path, f"cannot open ({exc.strerror})") from None
    if head.startswith(MCAP_MAGIC):
        return LogFormat.MCAP
    if head == BAG1_MAGIC:
        return LogFormat.ROS1
    raise LogError(path, "not a log: neither MCAP, ROS 1 bag nor ROS 2 bag folder")


def _listed(schema: Schema) -> str:
    """A topic's type as ``TopicInfo`` lists it: the ROS type, or for a channel that is only
    copied its schema and encoding, e.g. ``foxglove.Log (protobuf, not read)`` (so no camera or
    contract topic is ever taken for one)."""
    if schema.readable:
        return schema.msgtype
    return f"{schema.msgtype or 'no schema'} ({schema.encoding or 'no encoding'}, not read)"


def _damaged(fmt: str, exc: Exception) -> str:
    """The problem of a log a reader failed on: its words, or its kind when it has none (mcap's
    ``EndOfFile()``: the file ends inside a record)."""
    text = str(exc)
    if fmt == "ros1" and ("not indexed" in text or "index looks damaged" in text):
        return (
            "corrupt or truncated ros1 log (no readable index: a recording that did not finish, "
            "e.g. a .bag.active; `rosbag reindex` rebuilds the index)"
        )
    if fmt.startswith("ros2") and isinstance(exc, KeyError) and exc.args in (("",), ("unknown",)):
        return (
            "a type was recorded without its message definition (rosbag2 leaves it empty where "
            "the recorder lacks the type's package), and rosbags cannot open such a sqlite3 bag; "
            "record with -s mcap, or convert the bag to mcap storage (ros2 bag convert)"
        )
    if isinstance(exc, OSError) and exc.errno == errno.EINVAL:  # a seek before the file's start
        return f"corrupt or truncated {fmt} log (too short to hold its header and footer)"
    cause = " ".join(str(exc).split()) or {"EndOfFile": "the file ends inside a record"}.get(
        type(exc).__name__, type(exc).__name__
    )
    return f"corrupt or truncated {fmt} log ({cause})"


@cache
def _differing_type(definition: str, msgtype: str, definition_encoding: str, encoding: str) -> str:
    """The first type a log's embedded ``definition`` of ``msgtype`` defines otherwise than the
    contract ("" when none does). Checked once per distinct text; the contract's own text (what
    tpi-logs writes) is the contract without parsing it."""
    ros1 = encoding == "ros1"
    try:
        own = ros1_msgdef(msgtype)[0] if ros1 else msgdef(msgtype)
    except KeyError:  # not a type of the contract in this encoding
        own = None
    if definition == own:
        return ""
    ours = ros1_typestore() if ros1 else typestore()
    try:
        theirs = parse_definition(definition, msgtype, definition_encoding)
    except Exception:  # a definition rosbags cannot parse: nothing to compare, trust the name
        theirs = {}
    for name, (_, fields) in theirs.items():
        if name in ours.fielddefs and _fields(fields) != _fields(ours.fielddefs[name][1]):
            return name
    return ""


class LogReader(Closing):
    """Read one log of any format; a context manager. Messages are streamed, never all loaded.

    ``topics`` (name → :class:`TopicInfo`), ``start_ns``/``end_ns`` (first and last log time),
    ``metadata`` (name → key/value strings; empty for ROS 1 bags) and ``publishing`` (topic →
    :class:`Publishing`, how its channel was published) are known after opening.
    """

    def __init__(self, path: Path, *, max_reorder_bytes: int = MAX_REORDER_BYTES) -> None:
        self.path = Path(path)
        self.max_reorder_bytes = max_reorder_bytes  # see MAX_REORDER_BYTES
        self.format = detect_format(self.path)
        self.topics: dict[str, TopicInfo] = {}
        self.start_ns = 0
        self.end_ns = 0
        self.metadata: dict[str, dict[str, str]] = {}
        self.publishing: dict[str, Publishing] = {}
        self._schemas: dict[str, Schema] = {}
        self._file: IO[bytes] | None = None
        self._mcap: SeekingReader | None = None
        self._bag: Bag1Reader | Bag2Reader | None = None
        self._connections: dict[str, list[Any]] = {}
        self._checked: set[str] = set()
        self._sequential = False  # an MCAP without summary: messages read from the file start
        self._lateness = 0  # ns, how far its messages come after later-logged ones at most
        self._order: tuple[list[str], array, array] | None = None  # topics, topic ids, times

    def __enter__(self) -> LogReader:
        try:
            if self.format is LogFormat.MCAP:
                self._open_mcap()
            else:
                self._open_bag()
        except LogError:
            self.close()
            raise
        except CRCValidationError as exc:
            self.close()
            raise LogError(self.path, _crc_problem(exc)) from None
        except Exception as exc:
            self.close()
            raise LogError(self.path, _damaged(self.format, exc)) from None
        return self

    def close(self) -> None:
        """Release the file; safe to call twice."""
        if self._bag is not None:
            self._bag.close()
        self._bag = None
        self._mcap = None
        if self._file is not None:
            self._file.close()
            self._file = None

    def _open_mcap(self) -> None:
        """Topics from the summary section; a complete file without one is scanned once.

        A file whose footer is missing (cut short while recording) raises in ``get_summary``
        and is refused as truncated. A complete file written without a summary, statistics
        or chunk index (a streaming writer) is read sequentially, its messages sorted by log
        time as they pass (``_scan_mcap``, ``_stream_sequential``).
        """
        self._file = self.path.open("rb")
        check_mcap_summary(self.path, self._file)
        self._file.seek(0)
        self._mcap = SeekingReader(self._file, validate_crcs=True)
        summary = self._mcap.get_summary()
        if summary is None or summary.statistics is None or not summary.chunk_indexes:
            self._scan_mcap()
            return
        counts = summary.statistics.channel_message_counts
        for channel in summary.channels.values():
            self._add_mcap_channel(channel, summary.schemas.get(channel.schema_id))
            self._add_topic(channel.topic, counts.get(channel.id, 0), self._schemas[channel.topic])
        self.start_ns = summary.statistics.message_start_time
        self.end_ns = summary.statistics.message_end_time
        self.metadata = {m.name: dict(m.metadata) for m in self._mcap.iter_metadata()}

    def _add_mcap_channel(self, channel: McapChannel, schema: McapSchema | None) -> None:
        """Check one MCAP channel and remember its ``Schema`` (message type, encodings).

        A channel of another encoding (json, protobuf, ...; a schemaless one) is kept as it is,
        to be listed and copied, never decoded: an MCAP file may mix them with ROS channels.
        A CDR or ROS 1 channel whose schema is not a ROS definition is refused.
        """
        if channel.metadata:
            self.publishing.setdefault(
                channel.topic, Publishing(metadata=tuple(sorted(channel.metadata.items())))
            )
        allowed = MCAP_ENCODINGS.get(channel.message_encoding)
        if allowed is None or schema is None:
            self._schemas[channel.topic] = Schema(
                schema.name if schema else "",
                channel.message_encoding,
                "",
                schema_encoding=schema.encoding if schema else "",
                data=bytes(schema.data) if schema else b"",
            )
            return
        # rosbag2 gives a type it found no definition for an empty schema (no encoding, no
        # text: Jazzy's action types, a vendor's messages): read it by name, like a Humble bag
        if schema.encoding not in allowed and (schema.encoding or schema.data):
            raise LogError(
                self.path,
                f"topic {channel.topic}: message encoding {channel.message_encoding!r} with "
                f"{schema.encoding!r} schemas (readable: cdr with ros2msg or ros2idl, ros1 with "
                "ros1msg)",
            )
        msgtype = schema.name
        if channel.message_encoding == "ros1" and "/msg/" not in msgtype:
            package, _, name = msgtype.partition("/")
            msgtype = f"{package}/msg/{name}"  # ROS 1 names have no /msg/; rosbags' have
        definition = schema.data.decode("utf-8")
        if not definition and msgtype in typestore().fielddefs:  # a type we know: its definition
            with contextlib.suppress(KeyError):  # (a ROS 1 spelling Noetic lacks stays empty)
                self._schemas[channel.topic] = schema_for(msgtype, channel.message_encoding)
                return
        self._schemas[channel.topic] = Schema(
            msgtype, channel.message_encoding, definition, "", schema.encoding
        )

    def _scan_mcap(self) -> None:
        """Read a summary-less MCAP once, start to end, for its channels, counts and times, and
        how late its messages come at most: ``_lateness``, the largest step back in log time
        from the latest message before one to it (0: the file is in log-time order). For a file
        out of order, each message's topic and log time are kept (10 bytes a message) to measure
        the window of the topics a stream reads (``reorder_window_ns``)."""
        assert self._file is not None
        self._file.seek(0)
        self._sequential = True
        schemas: dict[int, McapSchema] = {}
        channels: dict[int, McapChannel] = {}
        counts: dict[str, int] = {}
        times: list[int] = []
        names: dict[str, int] = {}
        order_topics, order_times = array("H"), array("q")
        for record in StreamReader(self._file, validate_crcs=True).records:
            if isinstance(record, McapMessage):
                channel = channels.get(record.channel_id)
                if channel is None:
                    raise LogError(self.path, f"message on unknown channel {record.channel_id}")
                counts[channel.topic] += 1
                order_topics.append(names.setdefault(channel.topic, len(names)))
                order_times.append(record.log_time)
                if not times:
                    times = [record.log_time, record.log_time]
                self._lateness = max(self._lateness, times[1] - record.log_time)
                times = [min(times[0], record.log_time), max(times[1], record.log_time)]
            elif isinstance(record, McapSchema):
                schemas[record.id] = record
            elif isinstance(record, McapChannel) and record.id not in channels:
                channels[record.id] = record
                self._add_mcap_channel(record, schemas.get(record.schema_id))
                counts.setdefault(record.topic, 0)
            elif isinstance(record, McapMetadata):
                self.metadata[record.name] = dict(record.metadata)
        for topic, count in counts.items():
            self._add_topic(topic, count, self._schemas[topic])
        self.start_ns, self.end_ns = times or (0, 0)
        if self._lateness:
            self._order = (list(names), order_topics, order_times)

    def reorder_window_ns(self, topics: Iterable[str] | None) -> int:
        """How far back in log time (ns) a message of ``topics`` (all when None) comes at most
        after a later-logged one of them in file order: the window a summary-less MCAP is sorted
        with while read (0: in order, or a file with a summary, whose index sorts it)."""
        if self._order is None:
            return 0
        names, ids, stamps = self._order
        chosen = None if topics is None else set(topics)
        wanted = [i for i, name in enumerate(names) if chosen is None or name in chosen]
        times = np.frombuffer(stamps, dtype=np.int64)[
            np.isin(np.frombuffer(ids, dtype=np.uint16), wanted)
        ]
        if not times.size:
            return 0
        return int(np.max(np.maximum.accumulate(times) - times))

    def _open_bag(self) -> None:
        # the bag readers are imported when a bag is read (~0.1 s of CPU for both)
        from rosbags.rosbag1 import Reader as Bag1Reader
        from rosbags.rosbag2 import Reader as Bag2Reader

        bag: Bag1Reader | Bag2Reader
        if self.format is LogFormat.ROS1:
            bag = Bag1Reader(self.path)
        else:
            custom = _bag2_metadata(self.path).get("custom_data") or {}
            for key, value in custom.items():
                name, _, field = str(key).rpartition(".")
                self.metadata.setdefault(name, {})[field] = str(value)
            if self.format is LogFormat.ROS2:
                _check_sqlite_size(self.path)
            bag = Bag2Reader(self.path)
        bag.open()
        encoding = self.format.encoding
        self._bag = bag
        for conn in bag.connections:
            self._connections.setdefault(conn.topic, []).append(conn)
            self.publishing.setdefault(conn.topic, _bag_publishing(conn.ext))
            idl = conn.msgdef.format is MessageDefinitionFormat.IDL
            schema = Schema(
                conn.msgtype, encoding, conn.msgdef.data, conn.digest, "ros2idl" if idl else ""
            )
            if not schema.definition and conn.msgtype in typestore().fielddefs:
                schema = schema_for(conn.msgtype, encoding)  # old bags carry no definitions
            self._add_topic(conn.topic, conn.msgcount, schema)
        if bag.message_count:
            self.start_ns = bag.start_time
            self.end_ns = bag.end_time - 1  # rosbags: "after the latest message"

    def _add_topic(self, topic: str, count: int, schema: Schema) -> None:
        have = self.topics.get(topic)
        if have is not None and have.msgtype != _listed(schema):
            raise LogError(
                self.path, f"topic {topic} has two types, {have.msgtype} and {schema.msgtype}"
            )
        self.topics[topic] = TopicInfo(topic, _listed(schema), count + (have.count if have else 0))
        self._schemas[topic] = schema

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[Message]:
        """Stream the messages of ``topics`` (all when ``None``) in log-time order."""
        wanted = list(self.topics) if topics is None else [t for t in topics if t in self.topics]
        if not wanted:
            return
        seen = dict.fromkeys(wanted, 0)
        for message in self._stream(wanted):
            seen[message.topic] += 1
            yield message
        if self._file is not None and self.format is LogFormat.MCAP:
            check_mcap_data(self.path, self._file)
        for topic, count in seen.items():
            if count != self.topics[topic].count:
                raise LogError(
                    self.path,
                    f"{topic}: {count} messages where the index says {self.topics[topic].count}"
                    " (truncated or corrupt log)",
                )

    def _stream(self, wanted: list[str]) -> Iterator[Message]:
        yield from self._in_words(self._read(wanted))

    def _in_words(self, items: Iterator[T]) -> Iterator[T]:
        """``items`` as they come; what a reader library raises on the way is a ``LogError``."""
        try:
            yield from items
        except LogError:
            raise
        except CRCValidationError as exc:
            raise LogError(self.path, _crc_problem(exc)) from None
        except Exception as exc:
            raise LogError(self.path, _damaged(self.format, exc)) from None

    def _read(self, wanted: list[str]) -> Iterator[Message]:
        if self._mcap is not None and self._sequential:
            yield from self._stream_sequential(set(wanted))
        elif self._mcap is not None:
            for _, channel, record in self._mcap.iter_messages(topics=wanted):
                yield self._mcap_message(channel.topic, record)
        elif self._bag is not None:
            connections = [c for t in wanted for c in self._connections[t]]
            for conn, stamp, raw in self._bag.messages(connections=connections):
                schema = self._schemas[conn.topic]
                yield Message(conn.topic, schema.msgtype, stamp, bytes(raw), schema)
        else:
            raise LogError(self.path, "LogReader used outside its `with` block")

    def _stream_sequential(self, wanted: set[str]) -> Iterator[Message]:
        """Messages of a summary-less MCAP in log-time order (ties in file order).

        MCAP allows messages out of log-time order (a writer of several threads), and without
        the summary's index nothing sorts them but the reader. No message of ``wanted`` comes
        more than ``reorder_window_ns(wanted)`` after one of them logged later, so a message is
        certain of its place once the stream has passed that far beyond it: only the messages
        of that window are held (none for topics in order, whatever the other topics do), up to
        ``max_reorder_bytes`` of them: more is a ``LogError`` that says how to sort the file.
        """
        assert self._file is not None
        window = self.reorder_window_ns(wanted)
        self._file.seek(0)
        channels: dict[int, str] = {}
        held: list[tuple[int, int, str, McapMessage]] = []  # (log time, file order, ...)
        held_bytes, latest = 0, None
        for n, record in enumerate(StreamReader(self._file, validate_crcs=True).records):
            if isinstance(record, McapChannel):
                channels[record.id] = record.topic
            elif isinstance(record, McapMessage):
                topic = channels[record.channel_id]
                if topic not in wanted:
                    continue
                latest = record.log_time if latest is None else max(latest, record.log_time)
                heapq.heappush(held, (record.log_time, n, topic, record))
                held_bytes += len(record.data)
                while held and held[0][0] <= latest - window:
                    _, _, held_topic, held_record = heapq.heappop(held)
                    held_bytes -= len(held_record.data)
                    yield self._mcap_message(held_topic, held_record)
                if held_bytes > self.max_reorder_bytes:
                    raise LogError(self.path, self._unsortable(window))
        while held:
            _, _, held_topic, held_record = heapq.heappop(held)
            yield self._mcap_message(held_topic, held_record)

    def _unsortable(self, window: int) -> str:
        """Why a summary-less MCAP is not sorted while read, and the commands that sort it."""
        name = self.path.name
        return (
            f"messages out of log-time order by up to {window / 1e9:.3g} s: sorting them while "
            f"reading would hold over {_size(self.max_reorder_bytes)} of them (a file "
            f"without an index); rewrite it in order: `mcap recover {name} -o indexed.mcap`, "
            "then `mcap sort indexed.mcap -o sorted.mcap`"
        )

    def _mcap_message(self, topic: str, record: McapMessage) -> Message:
        schema = self._schemas[topic]
        return Message(
            topic,
            schema.msgtype,
            record.log_time,
            record.data,
            schema,
            record.publish_time,
            record.sequence,
        )

    def attachments(self) -> Iterator[Attachment]:
        """The files an MCAP log carries beside its messages, in file order (none for bags).

        Read from the summary's attachment index where it lists them all, else by one pass over
        the file's top-level records (chunks are skipped, not decompressed). Call it outside a
        :meth:`messages` loop: both read the one file.
        """
        if self._file is None or self.format is not LogFormat.MCAP:
            return
        yield from self._in_words(self._mcap_attachments())

    def _mcap_attachments(self) -> Iterator[Attachment]:
        assert self._file is not None
        summary = None if self._sequential or self._mcap is None else self._mcap.get_summary()
        indexes = summary.attachment_indexes if summary is not None else []
        stats = summary.statistics if summary is not None else None
        if stats is not None and stats.attachment_count == len(indexes):
            offsets = [index.offset for index in indexes]
        else:
            offsets = [0]  # not all indexed: read the file from its start
        for offset in offsets:
            self._file.seek(offset)
            records = StreamReader(
                self._file, skip_magic=offset > 0, emit_chunks=True, validate_crcs=True
            ).records
            for record in records:
                if isinstance(record, McapAttachment):
                    yield Attachment(
                        record.name,
                        record.media_type,
                        bytes(record.data),
                        record.create_time,
                        record.log_time,
                    )
                    if offset:
                        break  # the one record this index entry points at

    def _check_definition(self, topic: str, schema: Schema) -> None:
        """Refuse to decode a topic whose embedded definition differs from the contract's."""
        if topic in self._checked:
            return
        name = _differing_type(
            schema.definition, schema.msgtype, schema.definition_encoding, schema.encoding
        )
        if name:
            raise LogError(
                self.path, f"{topic}: the log's definition of {name} differs from the contract"
            )
        self._checked.add(topic)

    def decode(self, message: Message) -> object:
        """The message as a :func:`typestore` object (ROS 2 shaped, for every format)."""
        if not message.schema.readable:
            raise LogError(self.path, f"{message.topic}: {_listed(message.schema)}")
        types = typestore()
        if message.msgtype not in types.fielddefs:
            raise LogError(self.path, f"{message.topic}: type {message.msgtype} is unknown")
        self._check_definition(message.topic, message.schema)
        try:
            raw = message.raw
            if message.schema.encoding == "ros1":  # byte-level conversion, drops Header.seq
                raw = types.ros1_to_cdr(raw, message.msgtype)
            return types.deserialize_cdr(raw, message.msgtype)
        except (SerdeError, ValueError, IndexError, AssertionError) as exc:
            raise LogError(
                self.path, f"{message.topic}: cannot decode as {message.msgtype} ({exc})"
            ) from None
