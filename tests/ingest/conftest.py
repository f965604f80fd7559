"""Real logs for the ingest tests: written by the sample world's recorder into a session folder."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from tpi_logs.logs.read import LogReader
from tpi_logs.logs.write import LogWriter
from tpi_logs.sample.record import write_log
from tpi_logs.sample.world import make_demonstration

Transform = Callable[[str, str, Any], list[tuple[str, str, Any]]]


@pytest.fixture(scope="session")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two demonstrations in all formats (JPEG and raw rgb8 frames) and one task scene."""
    out = tmp_path_factory.mktemp("logs")
    demo1, demo5 = make_demonstration(1, 1), make_demonstration(5, 2)
    return {
        "mcap": write_log(out / "exp1_subj01.mcap", demo1, "mcap"),
        "ros1": write_log(out / "exp1_subj01.bag", demo1, "ros1"),
        "ros2": write_log(out / "exp1_subj01_ros2", demo1, "ros2"),
        "exp5": write_log(out / "exp5_subj02.mcap", demo5, "mcap"),
        "exp5_raw": write_log(out / "exp5_subj02_raw", demo5, "ros2-mcap", compressed=False),
        "task": write_log(out / "task_exp5_subj02.mcap", demo5, "mcap", task=True),
    }


def rewrite(src: Path, dst: Path, fmt: str, transform: Transform) -> Path:
    """Copy a log message by message through ``transform`` (decoded in, typestore objects out)."""
    with LogReader(src) as reader, LogWriter(dst, fmt) as writer:
        for message in reader.messages():
            for topic, msgtype, msg in transform(
                message.topic, message.msgtype, reader.decode(message)
            ):
                writer.write(topic, msgtype, msg, message.stamp_ns)
    return dst
