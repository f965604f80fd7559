"""``plan`` keeps an MCAP task's publish times and sequence numbers.

An MCAP message record holds its log time (when the recorder got it), its publish time (when
it was sent; rosbag2's send timestamp) and a sequence number. The planned log wrote every copied
message with its log time as publish time and sequence 0: the transport latency a user reads
from the two, and the gaps the sequence numbers show, were gone. The task is the committed
sample task rewritten by mcap's own writer with publish times 3 ms before the log times and
per-channel sequence numbers; the planned log is read back by mcap's reader.
"""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter

from tests.commands import tpi
from tests.foreign import SAMPLES
from tests.mcap_copies import ChannelCopies

TASK = SAMPLES / "task_exp5_subj02.mcap"
LATENCY_NS = 3_000_000


def sent_early(dst: Path) -> Path:
    with TASK.open("rb") as src, dst.open("wb") as out:
        writer = McapWriter(out)
        writer.start(profile="ros2", library="tests (mcap writer)")
        copies = ChannelCopies(writer)
        sequence: dict[int, int] = {}
        for schema, channel, message in make_reader(src).iter_messages(log_time_order=True):
            sequence[channel.id] = sequence.get(channel.id, 0) + 2  # every other one recorded
            writer.add_message(
                copies.channel(schema, channel),
                message.log_time,
                message.data,
                message.log_time - LATENCY_NS,
                sequence[channel.id],
            )
        writer.finish()
    return dst


def times(path: Path) -> dict[str, list[tuple[int, int, int]]]:
    """topic → ``(log time, publish time, sequence)`` of each message, in log-time order."""
    out: dict[str, list[tuple[int, int, int]]] = {}
    with path.open("rb") as f:
        for _, channel, m in make_reader(f).iter_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((m.log_time, m.publish_time, m.sequence))
    return out


def test_the_planned_log_keeps_publish_times_and_sequence_numbers(
    store: Path, tmp_path: Path
) -> None:
    task = sent_early(tmp_path / "task.mcap")
    before = times(task)
    out = tmp_path / "task.planned.mcap"
    ran = tpi("plan", "--task", task, "--store", store, "--out", out)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    after = times(out)
    assert {topic: after[topic] for topic in before} == before
