"""``plan`` keeps an MCAP task's attachments in the planned log.

MCAP files carry attachments beside the messages: a calibration file, a robot description,
notes (``mcap add attachment``, Foxglove, custom recorders). The planned log is the task copied
with the plan's channels added, but the copy dropped every attachment without a word. The task
here is the committed sample task rewritten by mcap's own writer with two attachments, with and
without a summary section (a streaming writer); the planned log is read back by mcap's reader.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter

from tests.commands import tpi
from tests.foreign import SAMPLES
from tests.mcap_copies import STREAMING, ChannelCopies

TASK = SAMPLES / "task_exp5_subj02.mcap"
ATTACHED = [  # (name, media type, bytes, create time, log time)
    ("camchain.yaml", "application/yaml", b"cam0:\n  camera_model: pinhole\n", 1, 1_700_000_000),
    ("notes.txt", "text/plain", "Versuch 3, Tisch für Zwei\n".encode(), 0, 1_700_000_500),
]


def with_attachments(dst: Path, *, summary: bool) -> Path:
    """The sample task's messages and metadata, and ``ATTACHED``, written by mcap's writer."""
    with TASK.open("rb") as src, dst.open("wb") as out:
        reader = make_reader(src)
        writer = McapWriter(out, **({} if summary else STREAMING))
        writer.start(profile="ros2", library="tests (mcap writer)")
        copies = ChannelCopies(writer)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            writer.add_message(
                copies.channel(schema, channel),
                message.log_time,
                message.data,
                message.publish_time,
            )
        for name, media_type, data, created, logged in ATTACHED:
            writer.add_attachment(created, logged, name, media_type, data)
        writer.finish()
    return dst


def attachments(path: Path) -> list[tuple[str, str, bytes, int, int]]:
    with path.open("rb") as f:
        return [
            (a.name, a.media_type, bytes(a.data), a.create_time, a.log_time)
            for a in make_reader(f).iter_attachments()
        ]


@pytest.mark.parametrize("summary", [True, False], ids=["indexed", "streaming"])
def test_the_planned_log_holds_the_task_s_attachments(
    summary: bool, store: Path, tmp_path: Path
) -> None:
    task = with_attachments(tmp_path / "task.mcap", summary=summary)
    assert attachments(task) == ATTACHED
    out = tmp_path / "task.planned.mcap"
    ran = tpi("plan", "--task", task, "--store", store, "--out", out)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert attachments(out) == ATTACHED
