"""A summary-less MCAP whose messages are not in log-time order.

MCAP allows messages in any order; a reader with the summary's chunk index sorts them, one
without it must sort them itself. A writer of several threads (each message written when its
thread gets the lock) leaves the file so, and a streaming writer leaves no summary. Such a file
was read in file order, and ingest refused it: "neither header stamps nor log times increase
(log times go backwards ...)". The file here is written by mcap's own writer, the messages of
the committed sample in an order jittered by up to 120 ms of log time.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from tests.commands import tpi
from tests.foreign import SAMPLES
from tests.mcap_copies import STREAMING, ChannelCopies
from tpi_logs.logs.read import LogReader

SAMPLE = SAMPLES / "exp1_subj01.mcap"
JITTER_NS = 120_000_000


def _messages(path: Path) -> list[tuple[int, str, bytes]]:
    """``(log time, topic, bytes)`` of every message, by mcap's reader in log-time order."""
    with path.open("rb") as f:
        return [
            (m.log_time, c.topic, bytes(m.data))
            for _, c, m in make_reader(f).iter_messages(log_time_order=True)
        ]


def unordered(src: Path, dst: Path) -> Path:
    """``src``'s messages written in the order of their log time plus a seeded jitter."""
    with src.open("rb") as f:
        rows = list(make_reader(f).iter_messages(log_time_order=True))
    jitter = random.Random(0)
    rows.sort(key=lambda row: row[2].log_time + jitter.randrange(JITTER_NS))
    with dst.open("wb") as out:
        writer = McapWriter(out, compression=CompressionType.ZSTD, **STREAMING)
        writer.start(profile="ros2", library="tests (mcap writer, several threads)")
        copies = ChannelCopies(writer)
        for schema, channel, message in rows:
            writer.add_message(
                copies.channel(schema, channel),
                message.log_time,
                message.data,
                message.publish_time,
            )
        writer.finish()
    return dst


@pytest.fixture(scope="module")
def jittered(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return unordered(SAMPLE, tmp_path_factory.mktemp("unordered") / "jittered.mcap")


def test_the_file_is_out_of_order_and_has_no_summary(jittered: Path) -> None:
    with jittered.open("rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is None
        times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]
    assert times != sorted(times)


def test_messages_come_out_in_log_time_order_every_one_once(jittered: Path) -> None:
    with LogReader(jittered) as reader:
        read = [(m.stamp_ns, m.topic, m.raw) for m in reader.messages()]
        some = [m.stamp_ns for m in reader.messages(["/stereo/right/camera_info"])]
    assert [t for t, _, _ in read] == sorted(t for t, _, _ in read)
    assert sorted(read) == sorted(_messages(SAMPLE))
    assert some == sorted(t for t, topic, _ in read if topic == "/stereo/right/camera_info")


def test_ingest_makes_the_ordered_log_s_template(jittered: Path, tmp_path: Path) -> None:
    store = tmp_path / "s.sqlite"
    ran = tpi("ingest", jittered, "--store", store)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert "1 ingested" in ran.stdout
    again = tpi("ingest", SAMPLE, "--store", store)  # the same demonstration, in order
    assert again.returncode == 0, again.stdout + again.stderr
    assert "1 already present" in again.stdout
