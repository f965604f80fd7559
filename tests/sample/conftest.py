"""Shared, real artefacts of the sample world: one short demonstration written in every format."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

from tests.conftest import SampleLogs
from tpi_logs.logs.formats import LogFormat
from tpi_logs.sample.record import log_name, write_log
from tpi_logs.sample.world import Demonstration, make_demonstration

EXPERIMENT, SUBJECT, RATE_HZ = 5, 7, 10.0
"""A short demonstration with a waypoint, at 10 Hz: its whole motion in 25 frames (49 at the
world's 20 Hz). What the format tests assert (every message in every format, counts per frame,
ground truth to its rounding) holds frame by frame, at any rate."""


@pytest.fixture(scope="session")
def demo() -> Demonstration:
    return make_demonstration(EXPERIMENT, SUBJECT, seed=0, rate_hz=RATE_HZ)


@pytest.fixture(scope="session")
def logs(sample_logs: SampleLogs, demo: Demonstration) -> dict[LogFormat, Path]:
    """The demonstration as MCAP, ROS 2 (sqlite3), ROS 2 (mcap storage) and ROS 1 logs, each
    written by the sample recorder once per run: in the session's sample-logs folder that the
    pytest-xdist workers share, by one worker under a file lock, into a temporary name renamed
    into place."""
    folder = sample_logs.root / f"sample-{RATE_HZ:g}hz"
    folder.mkdir(exist_ok=True)
    out = {}
    for fmt in LogFormat:
        path = folder / log_name(EXPERIMENT, SUBJECT, fmt)
        with open(folder / f".{path.name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # another worker may be writing it
            if not path.exists():
                partial = folder / f".partial-{os.getpid()}" / path.name  # bags name files after it
                partial.parent.mkdir(exist_ok=True)
                write_log(partial, demo, fmt).rename(path)
        out[fmt] = path
    return out
