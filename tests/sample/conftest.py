"""Shared, real artefacts of the sample world: one short demonstration written in every format."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

from tests.conftest import SampleLogs
from tpi_logs.logs.formats import LogFormat
from tpi_logs.sample.record import log_name, write_logs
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
    """The demonstration as MCAP, ROS 2 (sqlite3), ROS 2 (mcap storage) and ROS 1 logs, written
    by the sample recorder once per run, all four from one rendering (``write_logs``): in the
    session's sample-logs folder that the pytest-xdist workers share, by one worker under a file
    lock, into temporary names renamed into place."""
    folder = sample_logs.root / f"sample-{RATE_HZ:g}hz"
    folder.mkdir(exist_ok=True)
    out = {fmt: folder / log_name(EXPERIMENT, SUBJECT, fmt) for fmt in LogFormat}
    with open(folder / ".logs.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another worker may be writing them
        missing = [fmt for fmt, path in out.items() if not path.exists()]
        if missing:
            partial = folder / f".partial-{os.getpid()}"  # bags name their files after the bag
            partial.mkdir(exist_ok=True)
            written = write_logs({fmt: partial / out[fmt].name for fmt in missing}, demo)
            for fmt, path in written.items():
                path.rename(out[fmt])
    return out
