"""Shared, real artefacts of the sample world: one short demonstration written in every format."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import SampleLogs, demonstration
from tpi_logs.logs.formats import LogFormat
from tpi_logs.sample.world import Demonstration

EXPERIMENT, SUBJECT = 5, 7  # a short demonstration (49 frames) with a waypoint


@pytest.fixture(scope="session")
def demo() -> Demonstration:
    return demonstration(EXPERIMENT, SUBJECT)  # seed 0


@pytest.fixture(scope="session")
def logs(sample_logs: SampleLogs) -> dict[LogFormat, Path]:
    """The demonstration as MCAP, ROS 2 (sqlite3), ROS 2 (mcap storage) and ROS 1 logs, written
    by the sample recorder once per run (none of them is committed)."""
    return {fmt: sample_logs.log(EXPERIMENT, SUBJECT, fmt) for fmt in LogFormat}
