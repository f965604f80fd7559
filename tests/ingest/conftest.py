"""Real logs for the ingest tests (the session's sample logs) and a log rewriter."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import SampleLogs
from tests.foreign import SAMPLES, Source, sample_records
from tpi_logs.logs.read import LogReader
from tpi_logs.logs.write import LogWriter

Transform = Callable[[str, str, Any], list[tuple[str, str, Any]]]


@pytest.fixture(scope="session")
def logs(sample_logs: SampleLogs) -> dict[str, Path]:
    """Two demonstrations in all formats (JPEG and raw rgb8 frames) and one task scene."""
    return {
        "mcap": sample_logs.log(1, 1, "mcap"),
        "ros1": sample_logs.log(1, 1, "ros1"),
        "ros2": sample_logs.log(1, 1, "ros2"),
        "exp5": sample_logs.log(5, 2, "mcap"),
        "exp5_raw": sample_logs.log(5, 2, "ros2-mcap", compressed=False),
        "task": sample_logs.log(5, 2, "mcap", task=True),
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


@pytest.fixture(scope="module")
def demo() -> Source:
    """The committed sample demonstration (1, 1), decoded by mcap and rosbags for
    ``tests/foreign.py`` to rewrite."""
    return sample_records(SAMPLES / "exp1_subj01.mcap")


@pytest.fixture(scope="module")
def task() -> Source:
    """Its task scene, decoded the same way."""
    return sample_records(SAMPLES / "task_exp1_subj01.mcap")
