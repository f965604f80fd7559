"""The reader sorts a summary-less, out-of-order MCAP holding at most ``max_reorder_bytes``.

A summary-less MCAP is sorted while read with a window as long as its messages come late
(``test_unordered_window.py``). A pathological file, one camera's frames all written after the
other's, makes that window the whole recording: every frame would be held. Beyond the cap the
file is refused in one line naming it and the ``mcap`` commands that rewrite it in order; within
it (a file whose frames are only swapped pairwise) it is read, sorted. The files are the
committed sample rewritten by mcap's own writer as a streaming recorder writes (no summary).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter

from tests.foreign import SAMPLES
from tests.mcap_copies import STREAMING, ChannelCopies
from tpi_logs.errors import LogError
from tpi_logs.logs.read import MAX_REORDER_BYTES, LogReader

SAMPLE = SAMPLES / "exp1_subj01.mcap"
LEFT = "/stereo/left/image_raw/compressed"


def rewritten(dst: Path, order) -> Path:  # type: ignore[no-untyped-def]
    """The sample's messages written by mcap's streaming writer in ``order(rows)``."""
    with SAMPLE.open("rb") as src:
        rows = list(make_reader(src).iter_messages(log_time_order=True))
    with dst.open("wb") as out:
        writer = McapWriter(out, **STREAMING)
        writer.start(profile="ros2", library="tests (mcap writer)")
        copies = ChannelCopies(writer)
        for schema, channel, message in order(rows):
            writer.add_message(
                copies.channel(schema, channel), message.log_time, message.data, message.log_time
            )
        writer.finish()
    return dst


def left_last(rows):  # type: ignore[no-untyped-def]
    return sorted(rows, key=lambda row: row[1].topic == LEFT)  # stable: left frames at the end


def pairs_swapped(rows):  # type: ignore[no-untyped-def]
    out = list(rows)
    for i in range(0, len(out) - 1, 2):
        out[i], out[i + 1] = out[i + 1], out[i]
    return out


def frame_bytes() -> int:
    with SAMPLE.open("rb") as src:
        return max(len(m.data) for _, c, m in make_reader(src).iter_messages() if c.topic == LEFT)


def test_a_file_whose_sorting_would_hold_too_much_is_refused_saying_how_to_sort_it(tmp_path):
    log = rewritten(tmp_path / "late.mcap", left_last)
    cap = 8 * frame_bytes()  # a few frames: the file would need all of them held
    with LogReader(log, max_reorder_bytes=cap) as reader, pytest.raises(LogError) as refused:
        list(reader.messages())
    text = str(refused.value)
    assert text.startswith(f"{log}: messages out of log-time order by up to 3.")
    assert f"would hold over {cap / 2**20:.3g} MiB of them" in text
    assert "`mcap recover late.mcap -o indexed.mcap`, then `mcap sort indexed.mcap" in text
    assert "\n" not in text
    with LogReader(log) as reader:  # the default cap holds the sample whole: read, sorted
        assert 100 * cap < MAX_REORDER_BYTES
        stamps = [m.stamp_ns for m in reader.messages()]
    assert stamps == sorted(stamps)


def test_a_file_out_of_order_by_little_is_read_under_the_same_cap(tmp_path):
    log = rewritten(tmp_path / "swapped.mcap", pairs_swapped)
    with LogReader(log, max_reorder_bytes=8 * frame_bytes()) as reader:
        assert reader.reorder_window_ns(None) > 0
        stamps = [m.stamp_ns for m in reader.messages()]
    with SAMPLE.open("rb") as src:
        expected = sorted(m.log_time for _, _, m in make_reader(src).iter_messages())
    assert stamps == expected
