"""The corruption corpus: damaged logs and stores are refused or reported, never used silently.

Every log is written by a real writer (mcap's ``McapWriter``, rosbags' bag writers, or the
sample recorder for our own MCAP) and then damaged in place: bytes flipped inside an MCAP
chunk, its summary or data section, a JPEG frame of a ROS 2 or ROS 1 bag, a CameraInfo that
changes mid-log, a truncated file. The oracle is the intact log: a damaged copy is refused
(a ``LogError`` / a failed ingest naming the problem) or it is the intact template, never a
silently different one.
"""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

import cv2
import numpy as np
import pytest
import simplejpeg
from mcap.writer import IndexType

from tests.commands import tpi
from tests.conftest import SampleLogs
from tests.faults.corpus import chunk_ranges, copy_bag, copy_mcap, flip, read_all
from tpi_logs.errors import LogError, StoreError
from tpi_logs.ingest.run import FAILED, ingest_paths
from tpi_logs.logs.read import LogReader, Message
from tpi_logs.logs.schemas import typestore
from tpi_logs.store import CHECKSUM_COLUMNS, SCHEMA_VERSION, TemplateStore, row_checksum

IMAGE_TOPIC = "/stereo/left/image_raw/compressed"
FLIPS = (0.5, 0.7, 0.9)


@pytest.fixture(scope="module")
def sample(sample_logs: SampleLogs) -> Path:
    """One demonstration recorded by the sample recorder (our MCAP, zstd chunks)."""
    return sample_logs.log(1, 1)


@pytest.fixture(scope="module")
def task(sample_logs: SampleLogs) -> Path:
    """The task scene of the sample demonstration (for ``plan``)."""
    return sample_logs.log(1, 1, task=True)


@pytest.fixture(scope="module")
def intact(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A store holding the intact sample's template, and its id (the oracle)."""
    store = sample_logs.store(tmp_path_factory.mktemp("oracle") / "store.sqlite", [(1, 1)])
    with sqlite3.connect(store) as db:
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    with TemplateStore(store) as opened:
        (summary,) = opened.summaries()
    return store, summary.id


@pytest.fixture
def store_copy(intact: tuple[Path, str], tmp_path: Path) -> Path:
    """A private copy of the intact store, to damage."""
    copy = tmp_path / "store.sqlite"
    shutil.copyfile(intact[0], copy)
    return copy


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


def test_a_flipped_chunk_of_a_summary_less_mcap_fails_its_crc(sample: Path, tmp_path: Path) -> None:
    log = copy_mcap(  # a streaming recorder: no summary, no indexes
        sample,
        tmp_path / "stream.mcap",
        use_summary_offsets=False,
        repeat_channels=False,
        repeat_schemas=False,
        use_statistics=False,
        index_types=IndexType.NONE,
    )
    assert read_all(log) > 0
    flip(log, int(log.stat().st_size * 0.5))
    with pytest.raises(LogError, match="chunk fails its CRC check"):
        read_all(log)


# --- the template store: checksummed rows, verified on every load --------------------------


def stored_array(store: Path, name: str) -> bytes:
    with sqlite3.connect(store) as db:
        return bytes(db.execute("SELECT data FROM arrays WHERE name = ?", (name,)).fetchone()[0])


def test_a_flipped_byte_of_a_stored_array_is_refused_by_plan_and_show(
    store_copy: Path, intact: tuple[Path, str], task: Path, tmp_path: Path
) -> None:
    """The byte is flipped in the file itself, where SQLite keeps the path's float64 values."""
    _, template_id = intact
    blob = stored_array(store_copy, "path_3d")
    content = store_copy.read_bytes()
    at = content.find(blob[:64])
    while at >= 0:  # the live page, and any stale copy SQLite keeps in a free page
        flip(store_copy, at + 7, 1)  # the top byte of the first float: a wildly different value
        at = content.find(blob[:64], at + 1)
    assert stored_array(store_copy, "path_3d") != blob
    for args in (
        ("plan", "--task", str(task), "--out", str(tmp_path / "p.mcap")),
        ("templates", "show", template_id),
    ):
        result = tpi(*args, "--store", str(store_copy))
        assert result.returncode != 0, args
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1, result.stderr
        assert str(store_copy) in lines[0] and template_id in lines[0]
        assert "checksum" in lines[0]
    assert not (tmp_path / "p.mcap").exists()


def test_a_changed_label_column_is_refused(store_copy: Path, intact: tuple[Path, str]) -> None:
    with sqlite3.connect(store_copy) as db:
        db.execute("UPDATE templates SET experiment = experiment + 4")
    with TemplateStore(store_copy) as store, pytest.raises(StoreError, match=intact[1]):
        store.summaries()


def test_an_unreadable_document_is_a_store_error(store_copy: Path) -> None:
    """Even with a matching checksum (a bug, not a flip), a broken row is a StoreError."""
    with sqlite3.connect(store_copy) as db:
        row = db.execute(f"SELECT {', '.join(CHECKSUM_COLUMNS)} FROM templates").fetchone()
        broken = list(row)
        broken[CHECKSUM_COLUMNS.index("document")] = "{not json"
        db.execute(
            "UPDATE templates SET document = ?, checksum = ?",
            (broken[CHECKSUM_COLUMNS.index("document")], row_checksum(broken)),
        )
    with TemplateStore(store_copy) as store, pytest.raises(StoreError, match="unreadable"):
        store.load_all()


def test_a_version_1_store_is_migrated_and_reads_the_same(
    store_copy: Path, intact: tuple[Path, str]
) -> None:
    with TemplateStore(intact[0]) as store:
        (expected,) = store.load_all()
    with sqlite3.connect(store_copy) as db:  # what a version 1 store looked like
        db.execute("ALTER TABLE templates DROP COLUMN checksum")
        db.execute("ALTER TABLE arrays DROP COLUMN checksum")
        db.execute("PRAGMA user_version = 1")
    with TemplateStore(store_copy) as store:
        (migrated,) = store.load_all()
    with sqlite3.connect(store_copy) as db:
        assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        assert db.execute("SELECT count(*) FROM arrays WHERE checksum = ''").fetchone()[0] == 0
    assert migrated.id == expected.id
    np.testing.assert_array_equal(migrated.path_3d, expected.path_3d)
    np.testing.assert_array_equal(
        migrated.scene.features["left"].descriptors, expected.scene.features["left"].descriptors
    )


# --- ROS bags (no checksum): decode warnings and content plausibility ----------------------


def damaged_jpeg(jpeg: bytes) -> tuple[int, bytes]:
    """The first 4-byte flip in the entropy-coded data that libjpeg warns about (it still
    decodes, with OpenCV, to a plausible frame), and the damaged JPEG."""
    for offset in range(len(jpeg) // 2, len(jpeg) - 16, 97):
        damaged = bytearray(jpeg)
        damaged[offset : offset + 4] = bytes(b ^ 0xFF for b in damaged[offset : offset + 4])
        try:
            simplejpeg.decode_jpeg(bytes(damaged), strict=True)
        except ValueError:
            decoded = cv2.imdecode(np.frombuffer(bytes(damaged), np.uint8), cv2.IMREAD_COLOR)
            if decoded is not None:
                return offset, bytes(damaged)
    raise AssertionError("no flip that libjpeg warns about")


def flip_in_file(path: Path, original: bytes, damaged: bytes) -> None:
    """Replace the one occurrence of ``original`` in ``path`` by ``damaged`` (same length)."""
    content = path.read_bytes()
    assert len(original) == len(damaged) and content.count(original) == 1
    at = content.index(original)
    with path.open("r+b") as f:
        f.seek(at)
        f.write(damaged)


def jpeg_of(bag: Path, index: int) -> bytes:
    with LogReader(bag) as reader:
        for i, message in enumerate(reader.messages([IMAGE_TOPIC])):
            if i == index:
                return bytes(reader.decode(message).data)
    raise AssertionError("no such frame")


def storage_file(bag: Path) -> Path:
    return next(bag.glob("*.db3")) if bag.is_dir() else bag


@pytest.mark.parametrize("fmt", ["ros2", "ros1"])
def test_a_jpeg_frame_that_decodes_with_a_warning_is_refused(
    sample: Path, tmp_path: Path, fmt: str
) -> None:
    bag = copy_bag(sample, tmp_path / ("bag" if fmt == "ros2" else "demo.bag"), fmt)
    jpeg = jpeg_of(bag, 20)
    offset, damaged = damaged_jpeg(jpeg)
    flip_in_file(
        storage_file(bag), jpeg[offset - 32 : offset + 32], damaged[offset - 32 : offset + 32]
    )
    (outcome,) = ingest_paths([bag], tmp_path / "store.sqlite")
    assert outcome.status == FAILED
    assert "corrupt JPEG frame" in outcome.reason and IMAGE_TOPIC in outcome.reason
    with TemplateStore(tmp_path / "store.sqlite") as store:
        assert len(store) == 0


def test_a_camera_info_that_changes_mid_log_is_refused(sample: Path, tmp_path: Path) -> None:
    """A flipped byte in a later CameraInfo's K of a ROS 2 bag: no CRC, but not plausible."""
    bag = copy_bag(sample, tmp_path / "bag", "ros2")
    topic = "/stereo/left/camera_info"
    with LogReader(bag) as reader:
        raw = [m.raw for m in reader.messages([topic])][30]
        k = np.asarray(reader.decode([m for m in reader.messages([topic])][30]).k)
    fx = k[0].tobytes()
    at = raw.index(fx)
    damaged = bytearray(raw)
    damaged[at + 6] ^= 0x01  # a slightly different focal length, still plausible on its own
    flip_in_file(storage_file(bag), raw, bytes(damaged))
    (outcome,) = ingest_paths([bag], tmp_path / "store.sqlite")
    assert outcome.status == FAILED
    assert "CameraInfo changes mid-log (K" in outcome.reason


def test_frames_that_change_size_before_any_camera_info_are_refused(
    sample: Path, tmp_path: Path
) -> None:
    """CameraInfo only at the end, one frame late in the log re-encoded at another size."""
    counts: dict[str, int] = {}
    with LogReader(sample) as reader:
        infos = {t: reader.topics[t].count for t in reader.topics if t.endswith("camera_info")}

    def late_info_and_a_smaller_frame(message: Message) -> bytes | None:
        n = counts[message.topic] = counts.get(message.topic, 0) + 1
        if message.topic in infos and n < infos[message.topic]:
            return None  # keep only the last CameraInfo of each camera
        if message.topic == IMAGE_TOPIC and n == 40:
            msg = typestore().deserialize_cdr(message.raw, message.msgtype)
            rgb = simplejpeg.decode_jpeg(bytes(msg.data), colorspace="RGB")
            small = cv2.resize(rgb, (rgb.shape[1] // 2, rgb.shape[0] // 2))
            msg.data = np.frombuffer(simplejpeg.encode_jpeg(small, colorspace="RGB"), np.uint8)
            return bytes(typestore().serialize_cdr(msg, message.msgtype))
        return message.raw

    log = copy_mcap(sample, tmp_path / "resized.mcap", transform=late_info_and_a_smaller_frame)
    (outcome,) = ingest_paths([log], tmp_path / "store.sqlite")
    assert outcome.status == FAILED
    assert "frame where earlier frames are" in outcome.reason and IMAGE_TOPIC in outcome.reason


@pytest.mark.parametrize("fmt", ["mcap", "ros2", "ros1"])
def test_a_truncated_log_is_refused(sample: Path, tmp_path: Path, fmt: str) -> None:
    if fmt == "mcap":
        log = copy_mcap(sample, tmp_path / "cut.mcap")
    else:
        log = copy_bag(sample, tmp_path / ("cut" if fmt == "ros2" else "cut.bag"), fmt)
    data = storage_file(log)
    with data.open("r+b") as f:
        f.truncate(data.stat().st_size // 2)
    (outcome,) = ingest_paths([log], tmp_path / "store.sqlite")
    assert outcome.status == FAILED, outcome
    assert "truncated" in outcome.reason


@pytest.mark.parametrize("where", FLIPS)
def test_the_issue_flips_of_a_sample_log_never_make_a_different_template(
    sample: Path, store_copy: Path, intact: tuple[Path, str], tmp_path: Path, where: float
) -> None:
    """The issue's case: 4 bytes flipped at 50/70/90% of a recorded (zstd) sample log, ingested
    beside its intact template: refused, or (bytes no reader uses) the same template."""
    log = tmp_path / sample.name
    shutil.copyfile(sample, log)
    flip(log, int(log.stat().st_size * where))
    result = tpi("ingest", str(log), "--store", str(store_copy))
    assert "Traceback" not in result.stderr
    with TemplateStore(store_copy) as store:
        assert [s.id for s in store.summaries()] == [intact[1]], result.stdout
    assert result.returncode != 0 or "already present" in result.stdout


def test_a_corrupt_template_can_still_be_removed(
    store_copy: Path, intact: tuple[Path, str]
) -> None:
    """The way out the refusal names: ``templates rm ID`` works on the damaged row."""
    with sqlite3.connect(store_copy) as db:
        db.execute("UPDATE templates SET document = '{not json'")
    listed = tpi("templates", "list", "--store", str(store_copy))
    assert listed.returncode != 0 and len(listed.stderr.splitlines()) == 1
    assert f"templates rm {intact[1]}" in listed.stderr
    removed = tpi("templates", "rm", intact[1], "--store", str(store_copy))
    assert removed.returncode == 0, removed.stderr
    with TemplateStore(store_copy) as store:
        assert store.summaries() == []
