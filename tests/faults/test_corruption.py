"""The corruption corpus: damaged logs and stores are refused or reported, never used silently.

Every log is written by a real writer (mcap's ``McapWriter``, rosbags' bag writers, or the
sample recorder for our own MCAP) and then damaged in place: bytes flipped inside an MCAP
chunk, its summary or data section, a JPEG frame of a ROS 2 or ROS 1 bag, a CameraInfo that
changes mid-log, a truncated file. The oracle is the intact log: a damaged copy is refused
(a ``LogError`` / a failed ingest naming the problem) or it is the intact template, never a
silently different one.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.rosbag2 import Writer as Bag2Writer

from tpi_logs.errors import LogError
from tpi_logs.ingest.run import INGESTED, ingest_paths
from tpi_logs.logs.read import LogReader
from tpi_logs.logs.schemas import ros1_typestore, typestore
from tpi_logs.sample.record import write_log
from tpi_logs.sample.world import make_demonstration
from tpi_logs.store import TemplateStore

IMAGE_TOPIC = "/stereo/left/image_raw/compressed"
FLIPS = (0.5, 0.7, 0.9)


def tpi(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tpi_logs", *args], capture_output=True, text=True, timeout=300
    )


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


@pytest.fixture(scope="module")
def sample(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One demonstration recorded by the sample recorder (our MCAP, zstd chunks)."""
    out = tmp_path_factory.mktemp("corpus")
    return write_log(out / "demo.mcap", make_demonstration(1, 1), "mcap")


@pytest.fixture(scope="module")
def intact_id(sample: Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    """The template id of the intact sample (the oracle a damaged copy may only equal)."""
    store = tmp_path_factory.mktemp("oracle") / "store.sqlite"
    (outcome,) = ingest_paths([sample], store)
    assert outcome.status == INGESTED, outcome.reason
    return outcome.id


def copy_mcap(src: Path, dst: Path, *, chunk_crcs: bool = True, data_crcs: bool = False) -> Path:
    """``src``'s messages rewritten by mcap's own writer, uncompressed chunks."""
    with LogReader(src) as reader, dst.open("wb") as f:
        writer = McapWriter(
            f,
            compression=CompressionType.NONE,
            chunk_size=256 * 1024,
            enable_crcs=chunk_crcs,
            enable_data_crcs=data_crcs,
        )
        writer.start(profile="ros2", library="test-corpus")
        channels: dict[str, int] = {}
        for message in reader.messages():
            if message.topic not in channels:
                schema = writer.register_schema(
                    message.msgtype, "ros2msg", message.schema.definition.encode()
                )
                channels[message.topic] = writer.register_channel(message.topic, "cdr", schema)
            writer.add_message(
                channels[message.topic], message.stamp_ns, message.raw, message.stamp_ns
            )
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


# --- MCAP: chunk, summary and data-section CRCs -------------------------------------------


@pytest.mark.parametrize("where", FLIPS)
def test_a_flipped_mcap_chunk_fails_its_crc(sample: Path, tmp_path: Path, where: float) -> None:
    log = copy_mcap(sample, tmp_path / "flipped.mcap")
    offset = int(log.stat().st_size * where)
    assert any(a + 64 < offset < b for a, b in chunk_ranges(log)), "the flip must hit a chunk"
    assert read_all(log) > 0
    flip(log, offset)
    with pytest.raises(LogError, match="chunk fails its CRC check"):
        read_all(log)


def test_a_flipped_mcap_chunk_is_a_failed_ingest_and_stores_nothing(
    sample: Path, tmp_path: Path
) -> None:
    log = copy_mcap(sample, tmp_path / "flipped.mcap")
    flip(log, int(log.stat().st_size * 0.7))
    store = tmp_path / "store.sqlite"
    result = tpi("ingest", str(log), "--store", str(store))
    assert result.returncode != 0
    assert "CRC" in result.stdout + result.stderr
    assert "Traceback" not in result.stderr
    with TemplateStore(store) as opened:
        assert len(opened) == 0


def test_a_flipped_mcap_summary_fails_its_crc(sample: Path, tmp_path: Path) -> None:
    log = copy_mcap(sample, tmp_path / "summary.mcap")
    _, last_chunk_end = chunk_ranges(log)[-1]
    offset = log.stat().st_size - 200  # inside the summary section (indexes, statistics)
    assert offset > last_chunk_end
    flip(log, offset, 1)
    with pytest.raises(LogError, match="summary section fails its CRC check"):
        read_all(log)


def test_a_flipped_mcap_data_section_fails_its_crc(sample: Path, tmp_path: Path) -> None:
    """Without chunk CRCs, the data-section CRC (where the writer kept one) still catches it."""
    log = copy_mcap(sample, tmp_path / "data.mcap", chunk_crcs=False, data_crcs=True)
    offset = int(log.stat().st_size * 0.5)
    assert any(a + 64 < offset < b for a, b in chunk_ranges(log))
    flip(log, offset)
    with pytest.raises(LogError, match="data section fails its CRC check"):
        read_all(log)


def test_an_mcap_without_crcs_still_reads(sample: Path, tmp_path: Path) -> None:
    """A zero CRC means the writer kept none: nothing to check, the log reads as before."""
    log = copy_mcap(sample, tmp_path / "nocrc.mcap", chunk_crcs=False)
    with LogReader(sample) as reader:
        expected = sum(t.count for t in reader.topics.values())
    assert read_all(log) == expected


def summary_less(src: Path, dst: Path) -> Path:
    """``src`` rewritten by mcap's writer without summary or indexes (a streaming recorder)."""
    with LogReader(src) as reader, dst.open("wb") as f:
        writer = McapWriter(
            f,
            compression=CompressionType.NONE,
            chunk_size=256 * 1024,
            use_summary_offsets=False,
            use_chunking=True,
            repeat_channels=False,
            repeat_schemas=False,
            use_statistics=False,
            index_types=IndexType.NONE,
        )
        writer.start(profile="ros2", library="test-corpus")
        channels: dict[str, int] = {}
        for message in reader.messages():
            if message.topic not in channels:
                schema = writer.register_schema(
                    message.msgtype, "ros2msg", message.schema.definition.encode()
                )
                channels[message.topic] = writer.register_channel(message.topic, "cdr", schema)
            writer.add_message(
                channels[message.topic], message.stamp_ns, message.raw, message.stamp_ns
            )
        writer.finish()
    return dst


def test_a_flipped_chunk_of_a_summary_less_mcap_fails_its_crc(sample: Path, tmp_path: Path) -> None:
    log = summary_less(sample, tmp_path / "stream.mcap")
    assert read_all(log) > 0
    flip(log, int(log.stat().st_size * 0.5))
    with pytest.raises(LogError, match="chunk fails its CRC check"):
        read_all(log)
