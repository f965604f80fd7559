"""One writer for every log format of the contract: MCAP, ROS 2 bags (sqlite3, mcap), ROS 1 bags.

Messages are typestore objects (ROS 2 shaped, :func:`tpi_logs.logs.schemas.typestore`); the
writer serialises them as the format wants (CDR, or ROS 1 with ``seq`` = 0 in headers) and embeds
every definition. The output appears only when the writer closes without an exception.
"""

from __future__ import annotations

import contextlib
import sqlite3
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO, Protocol

from mcap.writer import CompressionType
from mcap.writer import Writer as McapFileWriter
from rosbags.typesys import Stores, get_typestore

from tpi_logs import __version__
from tpi_logs.atomic import atomic_path
from tpi_logs.errors import LogError, TpiError
from tpi_logs.logs.formats import (
    COMPRESSIONS,
    Attachment,
    LogFormat,
    Message,
    Publishing,
    Schema,
    schema_for,
)
from tpi_logs.logs.schemas import parse_definition, typestore

DEMO_INFO = "tpi_msgs/msg/DemoInfo"
LABELS_METADATA = "tpi_labels"
"""Name of the metadata record (MCAP) / custom_data prefix (ROS 2 bag) holding the labels."""
LIBRARY = f"tpi-logs {__version__}"


class _Backend(Protocol):
    def channel(self, topic: str, schema: Schema, publishing: Publishing) -> Any: ...
    def write(
        self,
        channel: Any,
        stamp_ns: int,
        data: bytes | memoryview,
        publish_ns: int | None = None,
        sequence: int = 0,
    ) -> None: ...
    def metadata(self, name: str, data: Mapping[str, str]) -> None: ...
    def close(self) -> None: ...


class _McapBackend:
    """A single .mcap file, ros2 profile, chunked and compressed.

    A copied channel keeps its message and schema encodings (CDR with ros2msg or ros2idl,
    ros1 with ros1msg, whose schema name is the ROS 1 ``pkg/Name``), so one file may hold both.
    """

    def __init__(self, path: Path, compression: str) -> None:
        self._file: BinaryIO = path.open("xb")
        kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
        self._writer = McapFileWriter(
            self._file, compression=kind.get(compression, CompressionType.NONE)
        )
        self._writer.start(profile="ros2", library=LIBRARY)
        self._schemas: dict[Schema, int] = {}

    def channel(self, topic: str, schema: Schema, publishing: Publishing) -> int:
        if schema not in self._schemas:
            self._schemas[schema] = self._register_schema(schema)
        return self._writer.register_channel(
            topic, schema.encoding, self._schemas[schema], dict(publishing.metadata)
        )

    def _register_schema(self, schema: Schema) -> int:
        """The id of ``schema`` in the file (0: a channel copied without a schema)."""
        if not schema.readable:  # copied as it came: its own schema bytes, or none
            named = schema.msgtype or schema.schema_encoding or schema.data
            if not named:
                return 0
            return self._writer.register_schema(schema.msgtype, schema.schema_encoding, schema.data)
        name = schema.msgtype
        if schema.encoding == "ros1":
            name = name.replace("/msg/", "/")
        encoding = schema.definition_encoding if schema.definition else schema.schema_encoding
        # a channel without a definition keeps its empty schema (see LogReader)
        return self._writer.register_schema(name, encoding, schema.definition.encode())

    def write(
        self,
        channel: int,
        stamp_ns: int,
        data: bytes | memoryview,
        publish_ns: int | None = None,
        sequence: int = 0,
    ) -> None:
        publish = stamp_ns if publish_ns is None else publish_ns
        self._writer.add_message(channel, stamp_ns, bytes(data), publish, sequence)

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        self._writer.add_metadata(name, dict(data))

    def attach(self, attachment: Attachment) -> None:
        a = attachment
        self._writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)

    def close(self) -> None:
        try:
            self._writer.finish()
        finally:
            self._file.close()


def _rihs01(schema: Schema) -> str:
    """The RIHS01 hash of a definition that came without one (e.g. from a bare .mcap file)."""
    store = get_typestore(Stores.EMPTY)
    store.register(parse_definition(schema.definition, schema.msgtype, schema.definition_encoding))
    return store.hash_rihs01(schema.msgtype)


class _BagBackend:
    """What rosbags' two bag writers share: one time per message, closing."""

    _bag: Any

    def write(
        self,
        channel: Any,
        stamp_ns: int,
        data: bytes | memoryview,
        publish_ns: int | None = None,
        sequence: int = 0,
    ) -> None:
        """A bag keeps one time per message, the log time (``publish_ns``, ``sequence``: none)."""
        self._bag.write(channel, stamp_ns, data)

    def close(self) -> None:
        self._bag.close()


class _Bag2Backend(_BagBackend):
    """A ROS 2 bag directory (rosbag2 version 9) with sqlite3 or mcap storage.

    A type that came without a definition our typestore could fill in (a Humble bag's vendor
    type, ``LogReader``) is declared as the input declared it: with none. In sqlite3 storage it
    gets no ``message_definitions`` row and an empty ``type_description_hash``, which rosbags'
    reader and rosbag2 read as a type without a definition (not an empty type, whose hash would
    be another's); mcap storage has a schema for every channel (rosbags' writer: ``ros2msg``,
    empty).
    """

    def __init__(self, path: Path, storage: str, compression: str) -> None:
        # the bag writers are imported when a bag is written (~0.1 s of CPU for both)
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Bag2Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

        plugin = StoragePlugin[storage]
        self._path, self._sqlite = path, plugin == StoragePlugin.SQLITE3
        self._undefined: set[str] = set()  # types declared without a definition
        self._bag = Bag2Writer(path, version=9, storage_plugin=plugin)
        if compression == "zstd":
            mode = (
                CompressionMode.STORAGE if plugin == StoragePlugin.MCAP else CompressionMode.MESSAGE
            )
            self._bag.set_compression(mode, CompressionFormat.ZSTD)
        self._bag.open()

    def channel(self, topic: str, schema: Schema, publishing: Publishing) -> Any:
        undefined = self._sqlite and not schema.definition
        if undefined:
            self._undefined.add(schema.msgtype)
            self._bag.added_types.add(schema.msgtype)  # rosbags then writes no definition row
        return self._bag.add_connection(
            topic,
            schema.msgtype,
            msgdef=schema.definition,
            rihs01=schema.digest or (_UNDEFINED if undefined else _rihs01(schema)),
            offered_qos_profiles=list(publishing.qos),
        )

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        for key, value in data.items():
            self._bag.set_custom_data(f"{name}.{key}", value)

    def close(self) -> None:
        """Close the bag; the types without a definition get an empty hash (class doc)."""
        if not self._undefined:
            self._bag.close()
            return
        self._bag.connections = [  # what metadata.yaml lists: written at close
            c._replace(digest="") if c.digest == _UNDEFINED else c for c in self._bag.connections
        ]
        self._bag.close()
        for db in self._path.glob("*.db3"):
            with contextlib.closing(sqlite3.connect(db)) as conn, conn:
                conn.execute(
                    "UPDATE topics SET type_description_hash = '' WHERE type_description_hash = ?",
                    (_UNDEFINED,),
                )


_UNDEFINED = "RIHS01_" + "0" * 64
"""The placeholder hash of a type without a definition while the bag is written (rosbags'
writer takes none empty); replaced by an empty hash when it closes."""


class _Bag1Backend(_BagBackend):
    """A ROS 1 bag (format 2.0) carrying ROS 1 definitions and md5sums."""

    def __init__(self, path: Path, compression: str) -> None:
        from rosbags.rosbag1 import Writer as Bag1Writer

        self._bag = Bag1Writer(path)
        if compression != "none":
            self._bag.set_compression(Bag1Writer.CompressionFormat[compression.upper()])
        self._bag.open()

    def channel(self, topic: str, schema: Schema, publishing: Publishing) -> Any:
        return self._bag.add_connection(
            topic,
            schema.msgtype,
            msgdef=schema.definition,
            md5sum=schema.digest,
            callerid=publishing.callerid,
            latching=publishing.latching,
        )

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        """ROS 1 bags have no metadata records: the labels travel on /tpi/demo_info only."""


def _open_backend(path: Path, fmt: LogFormat, compression: str) -> _Backend:
    if fmt is LogFormat.MCAP:
        return _McapBackend(path, compression)
    if fmt is LogFormat.ROS2:
        return _Bag2Backend(path, "SQLITE3", compression)
    if fmt is LogFormat.ROS2_MCAP:
        return _Bag2Backend(path, "MCAP", compression)
    return _Bag1Backend(path, compression)


_BAG_FILES = (".db3", ".db3-wal", ".db3-shm", ".db3-journal", ".mcap")


def is_bag_folder(path: Path) -> bool:
    """Whether ``path`` is a ROS 2 bag folder and nothing else: ``metadata.yaml`` and its storage
    files (``.db3`` with SQLite's journals, or ``.mcap``), no subfolders, nothing of the user's."""
    path = Path(path)
    try:
        entries = list(path.iterdir())
        metadata = (path / "metadata.yaml").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False
    if "rosbag2_bagfile_information" not in metadata:
        return False
    return all(
        e.name == "metadata.yaml"
        or (e.is_file() and not e.is_symlink() and e.name.endswith(_BAG_FILES))
        for e in entries
    )


class LogWriter:
    """Write one log; a context manager. The file or directory appears only on a clean close.

    ``compression`` is one of :data:`COMPRESSIONS` for the format (``None``: its default). An
    existing output is replaced only with ``overwrite``, and a folder only when it is a ROS 2 bag
    (:func:`is_bag_folder`); see :mod:`tpi_logs.atomic`.
    """

    def __init__(
        self,
        path: Path,
        fmt: LogFormat | str,
        *,
        compression: str | None = None,
        overwrite: bool = False,
    ) -> None:
        self.path = Path(path)
        self.overwrite = overwrite
        self.format = LogFormat(fmt)
        allowed = COMPRESSIONS[self.format]
        self.compression = compression or allowed[0]
        if self.compression not in allowed:
            raise TpiError(
                f"{self.path}: compression {self.compression!r} is not possible in "
                f"{self.format} logs (choose one of {', '.join(allowed)})"
            )
        self._atomic: contextlib.AbstractContextManager[Path] | None = None
        self._backend: _Backend | None = None
        self._channels: dict[str, tuple[Schema, Any]] = {}

    def __enter__(self) -> LogWriter:
        self._atomic = atomic_path(
            self.path,
            overwrite=self.overwrite,
            replaceable=is_bag_folder,
            folder=self.format.is_folder,
        )
        tmp = self._atomic.__enter__()
        try:
            self._backend = _open_backend(tmp, self.format, self.compression)
        except BaseException as exc:
            self._atomic.__exit__(type(exc), exc, exc.__traceback__)
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        assert self._atomic is not None and self._backend is not None
        atomic, self._atomic = self._atomic, None
        self._backend, backend = None, self._backend
        try:
            if exc is None:
                backend.close()
            else:
                with contextlib.suppress(Exception):
                    backend.close()
        except BaseException as err:
            atomic.__exit__(type(err), err, err.__traceback__)
            raise
        atomic.__exit__(exc_type, exc, tb)

    def _channel(self, topic: str, schema: Schema, publishing: Publishing | None = None) -> Any:
        if self._backend is None:
            raise TpiError(f"{self.path}: LogWriter used outside its `with` block")
        have = self._channels.get(topic)
        if have is None:
            have = (schema, self._backend.channel(topic, schema, publishing or Publishing()))
            self._channels[topic] = have
        elif have[0].msgtype != schema.msgtype:
            raise LogError(
                self.path, f"topic {topic} holds {have[0].msgtype}, cannot add {schema.msgtype}"
            )
        return have[1]

    def write(self, topic: str, msgtype: str, message: object, stamp_ns: int) -> None:
        """Serialise ``message`` (a :func:`typestore` object of ``msgtype``) onto ``topic``."""
        types = typestore()
        if msgtype not in types.types:
            raise LogError(self.path, f"unknown message type {msgtype}")
        try:
            data = types.serialize_cdr(message, msgtype)
            if self.format.encoding == "ros1":  # byte-level conversion, inserts Header.seq = 0
                data = types.cdr_to_ros1(data, msgtype)
        except Exception as exc:  # rosbags raises assorted errors for a wrong message object
            raise LogError(self.path, f"{topic}: cannot serialise as {msgtype}: {exc}") from exc
        channel = self._channel(topic, schema_for(msgtype, self.format.encoding))
        self._backend.write(channel, int(stamp_ns), data)  # type: ignore[union-attr]
        if msgtype == DEMO_INFO:
            self.set_metadata(LABELS_METADATA, demo_info_labels(message))

    def write_cdr(self, topic: str, msgtype: str, data: bytes, stamp_ns: int) -> None:
        """Write a message of ``msgtype`` given as its CDR bytes (e.g. built by
        :class:`tpi_logs.logs.cdr.CdrBuilder`), converted for the format as :meth:`write` does."""
        types = typestore()
        if msgtype not in types.types:
            raise LogError(self.path, f"unknown message type {msgtype}")
        if msgtype == DEMO_INFO:  # the labels metadata needs the decoded message
            self.write(topic, msgtype, types.deserialize_cdr(data, msgtype), stamp_ns)
            return
        if self.format.encoding == "ros1":
            try:
                data = types.cdr_to_ros1(data, msgtype)
            except Exception as exc:
                raise LogError(self.path, f"{topic}: not CDR of {msgtype}: {exc}") from exc
        channel = self._channel(topic, schema_for(msgtype, self.format.encoding))
        self._backend.write(channel, int(stamp_ns), data)  # type: ignore[union-attr]

    def write_raw(self, message: Message, publishing: Publishing | None = None) -> None:
        """Copy a message read by :class:`~tpi_logs.logs.read.LogReader` byte for byte.

        The copy keeps the original's definition and encodings (and in an MCAP file its publish
        time and sequence number), and the first message of a topic gives its channel
        ``publishing`` (``LogReader.publishing``: QoS, latching, MCAP channel metadata), if
        given. A bag holds one message encoding, which the input must have; an MCAP file holds
        any mix (the plan output is written in the format of its input).
        """
        if self.format is not LogFormat.MCAP and message.schema.encoding != self.format.encoding:
            raise LogError(
                self.path,
                f"{message.topic}: cannot copy {message.schema.encoding} bytes into a "
                f"{self.format} log",
            )
        channel = self._channel(message.topic, message.schema, publishing)
        self._backend.write(  # type: ignore[union-attr]
            channel, message.stamp_ns, message.raw, message.publish_ns, message.sequence
        )
        if message.msgtype == DEMO_INFO and message.schema.readable:
            raw = message.raw
            if message.schema.encoding == "ros1":
                raw = typestore().ros1_to_cdr(raw, DEMO_INFO)
            decoded = typestore().deserialize_cdr(raw, DEMO_INFO)
            self.set_metadata(LABELS_METADATA, demo_info_labels(decoded))

    def attach(self, attachment: Attachment) -> None:
        """Add a file beside the messages (MCAP only: the bag formats hold none)."""
        if not isinstance(self._backend, _McapBackend):
            raise TpiError(f"{self.path}: only an MCAP log (open, in a `with` block) holds files")
        self._backend.attach(attachment)

    def set_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Record key/value strings: an MCAP metadata record, ROS 2 ``custom_data`` (name.key).

        ROS 1 bags have no place for them; there the topics are the only record.
        """
        if self._backend is None:
            raise TpiError(f"{self.path}: LogWriter used outside its `with` block")
        self._backend.metadata(name, {str(k): str(v) for k, v in data.items()})


def demo_info_labels(message: Any) -> dict[str, str]:
    """The labels of a ``tpi_msgs/msg/DemoInfo`` as the strings a metadata record holds."""
    fields = ("kind", "experiment", "subject", "trial", "seed", "scene", "generator")
    return {name: str(getattr(message, name)) for name in fields}
