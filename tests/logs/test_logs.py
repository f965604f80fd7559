"""The one writer and reader, checked against the independent readers (rosbags, mcap)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Schema as McapSchema
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from rosbags.highlevel import AnyReader

from tests.logs.log_entries import Entry, plain
from tpi_logs.errors import LogError, TpiError
from tpi_logs.logs import LogFormat, LogReader, LogWriter, detect_format, typestore
from tpi_logs.logs.write import LABELS_METADATA

NAMES = {
    LogFormat.MCAP: "log.mcap",
    LogFormat.ROS2: "log_ros2",
    LogFormat.ROS2_MCAP: "log_ros2_mcap",
    LogFormat.ROS1: "log.bag",
}
"""File names of the logs; the ROS 1 one ends in .bag because AnyReader goes by suffix."""
LABELS = {
    "kind": "demonstration",
    "experiment": "3",
    "subject": "2",
    "trial": "4",
    "seed": "12345",
    "scene": "table",
    "generator": "tests",
}


def write_log(path: Path, fmt: LogFormat, entries: list[Entry], **kw: str) -> Path:
    with LogWriter(path, fmt, **kw) as writer:
        for e in entries:
            writer.write(e.topic, e.msgtype, e.message, e.stamp_ns)
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory, entries: list[Entry]) -> dict[LogFormat, Path]:
    root = tmp_path_factory.mktemp("logs")
    return {fmt: write_log(root / NAMES[fmt], fmt, entries) for fmt in LogFormat}


def expected(entries: list[Entry]) -> list[tuple[str, int, object]]:
    return [(e.topic, e.stamp_ns, plain(e.message)) for e in entries]


def read_all(path: Path) -> list[tuple[str, int, object]]:
    with LogReader(path) as reader:
        return [(m.topic, m.stamp_ns, plain(reader.decode(m))) for m in reader.messages()]


def by_topic(rows: list[tuple[str, int, object]]) -> dict[str, list[tuple[int, object]]]:
    """Rows grouped per topic: readers differ only in how they order equal stamps."""
    out: dict[str, list[tuple[int, object]]] = {}
    for topic, stamp, data in rows:
        out.setdefault(topic, []).append((stamp, data))
    return out


@pytest.mark.parametrize("fmt", list(LogFormat))
def test_reader_gives_back_what_was_written(
    logs: dict[LogFormat, Path], entries: list[Entry], fmt: LogFormat
) -> None:
    path = logs[fmt]
    assert detect_format(path) is fmt
    with LogReader(path) as reader:
        assert reader.format is fmt
        counts = {t: i.count for t, i in reader.topics.items()}
        assert counts == {t: sum(e.topic == t for e in entries) for t in {e.topic for e in entries}}
        assert {t: i.msgtype for t, i in reader.topics.items()} == {
            e.topic: e.msgtype for e in entries
        }
        assert (reader.start_ns, reader.end_ns) == (entries[0].stamp_ns, entries[-1].stamp_ns)
        stamps = [m.stamp_ns for m in reader.messages()]
        assert stamps == sorted(stamps)
        assert reader.metadata == ({} if fmt is LogFormat.ROS1 else {LABELS_METADATA: LABELS})
        only = list(reader.messages(["/tpi/plan/path", "/no/such/topic"]))
        assert [m.topic for m in only] == ["/tpi/plan/path"]
    rows = read_all(path)
    assert by_topic(rows) == by_topic(expected(entries))


def test_formats_hold_the_same_messages(logs: dict[LogFormat, Path]) -> None:
    contents = {fmt: sorted(read_all(path), key=repr) for fmt, path in logs.items()}
    assert len(contents[LogFormat.MCAP]) > 30
    for fmt in LogFormat:
        assert contents[fmt] == contents[LogFormat.MCAP], fmt


@pytest.mark.parametrize("fmt", list(LogFormat))
def test_rosbags_anyreader_decodes_everything(
    logs: dict[LogFormat, Path], entries: list[Entry], fmt: LogFormat
) -> None:
    rows = []
    with AnyReader([logs[fmt]]) as reader:  # no typestore given: only the embedded definitions
        for conn, stamp, raw in reader.messages():
            rows.append((conn.topic, stamp, plain(reader.deserialize(raw, conn.msgtype))))
    assert by_topic(rows) == by_topic(expected(entries))


def mcap_files(path: Path) -> list[Path]:
    return [path] if path.is_file() else sorted(path.glob("*.mcap"))


@pytest.mark.parametrize("fmt", [LogFormat.MCAP, LogFormat.ROS2_MCAP])
def test_mcap_ros2_decoder_decodes_everything(
    logs: dict[LogFormat, Path], entries: list[Entry], fmt: LogFormat
) -> None:
    (path,) = mcap_files(logs[fmt])
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[Ros2DecoderFactory()])
        header = reader.get_header()
        rows = [
            (channel.topic, message.log_time, plain(decoded))
            for schema, channel, message, decoded in reader.iter_decoded_messages()
        ]
        schemas = {s.name: s.encoding for s in reader.get_summary().schemas.values()}
    assert header.profile == "ros2"
    assert set(schemas.values()) == {"ros2msg"}
    assert by_topic(rows) == by_topic(expected(entries))


def test_mcap_file_is_chunked_and_compressed(
    logs: dict[LogFormat, Path], tmp_path: Path, entries: list[Entry]
) -> None:
    lz4 = write_log(tmp_path / "lz4.mcap", LogFormat.MCAP, entries, compression="lz4")
    for path, kind in ((logs[LogFormat.MCAP], "zstd"), (lz4, "lz4")):
        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
        assert summary.chunk_indexes
        assert {c.compression for c in summary.chunk_indexes} == {kind}
    assert by_topic(read_all(lz4)) == by_topic(expected(entries))


def test_ros1_bag_carries_ros1_definitions(
    logs: dict[LogFormat, Path], entries: list[Entry]
) -> None:
    """md5sums are the ROS 1 ones, and genpy (mcap_ros1) decodes with the bag's own text."""
    factory = Ros1DecoderFactory()
    with AnyReader([logs[LogFormat.ROS1]]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns["/stereo/left/image_raw"].digest == "060021388200f6f0f447d0fcd9c64743"
        assert conns["/stereo/left/camera_info"].digest == "c9a58c1b0b154e0e6da7578cb991d214"
        assert conns["/tpi/plan/path"].digest == "6227e2b7e9cce15051f669a5e197bbf7"
        assert "uint32 seq" in conns["/tpi/demo_info"].msgdef.data
        rows = []
        for i, (conn, stamp, raw) in enumerate(reader.messages()):
            schema = McapSchema(
                id=i + 1,
                name=conn.msgtype.replace("/msg/", "/"),
                encoding="ros1msg",
                data=conn.msgdef.data.encode(),
            )
            decode = factory.decoder_for("ros1", schema)
            assert decode is not None
            rows.append((conn.topic, stamp, plain(decode(raw))))
    assert by_topic(rows) == by_topic(expected(entries))


@pytest.mark.parametrize("fmt", list(LogFormat))
def test_write_raw_copies_byte_identically(
    logs: dict[LogFormat, Path], tmp_path: Path, entries: list[Entry], fmt: LogFormat
) -> None:
    copy = tmp_path / NAMES[fmt]
    extra = entries[-1]
    with LogReader(logs[fmt]) as reader, LogWriter(copy, fmt) as writer:
        originals = list(reader.messages())
        for message in originals:
            writer.write_raw(message)
        writer.write("/tpi/plan/new", extra.msgtype, extra.message, extra.stamp_ns + 1)
    with LogReader(copy) as reader:
        copies = [m for m in reader.messages() if m.topic != "/tpi/plan/new"]
        assert reader.topics["/tpi/plan/new"].count == 1
        assert reader.metadata == ({} if fmt is LogFormat.ROS1 else {LABELS_METADATA: LABELS})
    key = lambda m: (m.topic, m.stamp_ns, m.raw)  # noqa: E731
    assert sorted(map(key, copies)) == sorted(map(key, originals))
    assert {m.topic: m.schema for m in copies} == {m.topic: m.schema for m in originals}


def test_write_raw_refuses_other_encodings(logs: dict[LogFormat, Path], tmp_path: Path) -> None:
    """A bag holds one message encoding; an MCAP file any (tests/logs/test_mcap_variants.py)."""
    with LogReader(logs[LogFormat.MCAP]) as reader, LogWriter(tmp_path / "x.bag", "ros1") as w:
        message = next(reader.messages())
        with pytest.raises(LogError, match="cannot copy cdr bytes"):
            w.write_raw(message)


@pytest.mark.parametrize("fmt", list(LogFormat))
def test_failed_write_leaves_nothing_behind(
    tmp_path: Path, entries: list[Entry], fmt: LogFormat
) -> None:
    path = tmp_path / NAMES[fmt]
    with pytest.raises(RuntimeError, match="boom"), LogWriter(path, fmt) as writer:
        writer.write(entries[0].topic, entries[0].msgtype, entries[0].message, entries[0].stamp_ns)
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_wrong_use_is_a_clear_error(tmp_path: Path, entries: list[Entry]) -> None:
    with pytest.raises(TpiError, match="compression 'zstd' is not possible in ros1"):
        LogWriter(tmp_path / "a.bag", LogFormat.ROS1, compression="zstd")
    with LogWriter(tmp_path / "a.mcap", LogFormat.MCAP) as writer:
        e = entries[0]
        with pytest.raises(LogError, match=r"a\.mcap: unknown message type"):
            writer.write(e.topic, "nope_msgs/msg/Nope", e.message, e.stamp_ns)
        with pytest.raises(LogError, match="cannot serialise as sensor_msgs/msg/Image"):
            writer.write("/img", "sensor_msgs/msg/Image", e.message, e.stamp_ns)
        writer.write(e.topic, e.msgtype, e.message, e.stamp_ns)
        with pytest.raises(LogError, match="holds tpi_msgs/msg/DemoInfo"):
            other = entries[-1]
            writer.write(e.topic, other.msgtype, other.message, other.stamp_ns)


def consume(path: Path) -> None:
    with LogReader(path) as reader:
        for message in reader.messages():
            reader.decode(message)


def truncate(path: Path, keep: float) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


@pytest.mark.parametrize("fmt", list(LogFormat))
@pytest.mark.parametrize("keep", [0.5, 0.97])
def test_truncated_logs_give_log_error(
    logs: dict[LogFormat, Path], tmp_path: Path, fmt: LogFormat, keep: float
) -> None:
    import shutil

    path = tmp_path / NAMES[fmt]
    (shutil.copytree if logs[fmt].is_dir() else shutil.copy)(logs[fmt], path)
    for storage in (
        [path] if path.is_file() else [p for p in path.iterdir() if p.name != "metadata.yaml"]
    ):
        truncate(storage, keep)
    with pytest.raises(LogError) as err:
        consume(path)
    assert str(path) in str(err.value)


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (b"", "not a log"),
        (b"hello, this is a text file\n" * 10, "not a log"),
        (bytes(range(256)) * 40, "not a log"),
        (b"\x89MCAP0\r\n" + bytes(range(256)) * 40, "corrupt or truncated"),
        (b"#ROSBAG V2.0\n" + bytes(range(256)) * 40, "corrupt or truncated"),
    ],
)
def test_garbage_gives_log_error(tmp_path: Path, content: bytes, problem: str) -> None:
    path = tmp_path / "garbage.mcap"
    path.write_bytes(content)
    with pytest.raises(LogError, match=problem) as err:
        consume(path)
    assert str(path) in str(err.value)


def test_not_a_log_folder_or_missing_path(tmp_path: Path) -> None:
    with pytest.raises(LogError, match=r"without metadata\.yaml"):
        detect_format(tmp_path)
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information: {storage_identifier: x}")
    with pytest.raises(LogError, match="unsupported storage 'x'"):
        detect_format(tmp_path)
    (tmp_path / "metadata.yaml").write_text(": : [")
    with pytest.raises(LogError, match=r"unreadable ROS 2 bag metadata\.yaml"):
        LogReader(tmp_path)
    with pytest.raises(LogError, match=r"missing\.mcap: no such file"):
        LogReader(tmp_path / "missing.mcap")


def test_inputs_are_not_modified(logs: dict[LogFormat, Path]) -> None:
    def snapshot() -> dict[Path, bytes]:
        files = [
            p for path in logs.values() for p in ([path] if path.is_file() else path.iterdir())
        ]
        return {p: p.read_bytes() for p in files}

    before = snapshot()
    for path in logs.values():
        consume(path)
    assert snapshot() == before


def test_decode_gives_ros2_objects_for_ros1_bags(logs: dict[LogFormat, Path]) -> None:
    with LogReader(logs[LogFormat.ROS1]) as reader:
        message = next(reader.messages(["/stereo/left/camera_info"]))
        info = reader.decode(message)
    assert isinstance(info, typestore().types["sensor_msgs/msg/CameraInfo"])
    assert not hasattr(info.header, "seq")
    assert info.k[0] == 300.0 and info.p[3] == 0.0


def test_a_different_definition_is_refused_not_misread(tmp_path: Path) -> None:
    """A file whose DemoInfo is not ours (e.g. an old version) must not decode into garbage."""
    from mcap.writer import Writer

    path = tmp_path / "old.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2")
        schema = writer.register_schema("tpi_msgs/msg/DemoInfo", "ros2msg", b"string kind\n")
        channel = writer.register_channel("/tpi/demo_info", "cdr", schema)
        raw = b"\x00\x01\x00\x00" + (5).to_bytes(4, "little") + b"task\x00"
        writer.add_message(channel, 1, raw, 1)
        writer.finish()
    with LogReader(path) as reader:
        (message,) = reader.messages()
        assert message.raw == raw
        with pytest.raises(LogError, match="definition of tpi_msgs/msg/DemoInfo differs"):
            reader.decode(message)
