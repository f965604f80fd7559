"""Shared, real artefacts of the sample world: one short demonstration written in every format."""

from __future__ import annotations

from pathlib import Path

import pytest

from tpi_logs.logs.formats import LogFormat
from tpi_logs.sample.record import log_name, write_log
from tpi_logs.sample.world import Demonstration, make_demonstration

EXPERIMENT, SUBJECT = 5, 7  # a short demonstration (49 frames) with a waypoint


@pytest.fixture(scope="session")
def demo() -> Demonstration:
    return make_demonstration(EXPERIMENT, SUBJECT, seed=0)


@pytest.fixture(scope="session")
def logs(tmp_path_factory: pytest.TempPathFactory, demo: Demonstration) -> dict[LogFormat, Path]:
    """The demonstration as MCAP, ROS 2 (sqlite3), ROS 2 (mcap storage) and ROS 1 logs."""
    out = tmp_path_factory.mktemp("logs")
    return {
        fmt: write_log(out / log_name(EXPERIMENT, SUBJECT, fmt), demo, fmt) for fmt in LogFormat
    }
