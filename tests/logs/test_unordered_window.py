"""How many messages a summary-less, out-of-order MCAP makes the reader hold: only what the
topics read need.

A recorder may write one slow topic late: a latched ``/tf_static`` or the labels flushed when it
closes, stamped with the log time they arrived at. The reader sorts a summary-less file with a
window as long as the largest step back in log time; measured over every topic, the late one
made that window the whole recording, so reading only the cameras held every camera frame in
memory. The window is now measured over the topics read. The file is written by mcap's own
writer: the committed sample with ``/tpi/demo_info`` moved to the end of the file.
"""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter

from tests.foreign import SAMPLES
from tests.mcap_copies import STREAMING, ChannelCopies
from tpi_logs.logs.read import LogReader

SAMPLE = SAMPLES / "exp1_subj01.mcap"
LATE = "/tpi/demo_info"
CAMERAS = ["/stereo/left/image_raw/compressed", "/stereo/right/image_raw/compressed"]


def late_labels(dst: Path) -> Path:
    with SAMPLE.open("rb") as src:
        rows = list(make_reader(src).iter_messages(log_time_order=True))
    rows.sort(key=lambda row: row[1].topic == LATE)  # stable: the labels last, in file order
    with dst.open("wb") as out:
        writer = McapWriter(out, **STREAMING)
        writer.start(profile="ros2", library="tests (mcap writer)")
        copies = ChannelCopies(writer)
        for schema, channel, message in rows:
            writer.add_message(
                copies.channel(schema, channel), message.log_time, message.data, message.log_time
            )
        writer.finish()
    return dst


def test_the_window_is_measured_over_the_topics_read(tmp_path: Path) -> None:
    with LogReader(late_labels(tmp_path / "late.mcap")) as reader:
        assert reader.reorder_window_ns(None) > 3 * 10**9  # the labels: the whole recording
        assert reader.reorder_window_ns(CAMERAS) == 0  # the cameras came in order
        stamps = [m.stamp_ns for m in reader.messages(CAMERAS)]
        every = [(m.stamp_ns, m.topic) for m in reader.messages()]
    assert stamps == sorted(stamps) and len(stamps) == 2 * 62
    assert [t for t, _ in every] == sorted(t for t, _ in every)
    assert LATE in {topic for _, topic in every}
