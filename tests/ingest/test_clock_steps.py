"""A pause between stereo frames (a clock step, or the cameras stopping) is reported.

When the computer's clock is stepped while recording (chrony or ntpd correcting it after boot,
a PTP master taking over), header stamps and log times jump together. Ingest took a 3-second
demonstration whose clock stepped an hour forward as a template of 3603 s, without a word;
only a gap in the markers was reported, never one in the frames. The log is written by mcap's
own writer: the committed demonstration with every message from its middle on an hour later.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.commands import tpi
from tests.foreign import (
    FRAME_TYPES,
    STEREO,
    Record,
    Source,
    _restamped,
    _stamp_ns,
    rig_records,
    write_log,
)

STEP_NS = 3600 * 10**9


def stepped(demo: Source, at: int, step_ns: int) -> list[Record]:
    """The demonstration's frames with header stamps and log times ``step_ns`` later from the
    ``at``-th left frame on (both cameras, as one stepped clock stamps them)."""
    records = rig_records(demo, STEREO)
    lefts = [r.log_ns for r in records if r.topic == "/stereo/left/image_raw"]
    start = lefts[at] - 1_000_000  # the right frame of the pair comes ~0.3 ms before the left
    out = []
    for r in records:
        if r.log_ns >= start:
            msg = _restamped(demo.store, r.msg, _stamp_ns(r.msg) + step_ns)
            r = Record(
                r.topic, r.msgtype, r.log_ns + step_ns, msg if r.msgtype in FRAME_TYPES else r.msg
            )
        out.append(r)
    return out


@pytest.fixture(scope="module")
def clock_step(demo: Source, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("clock") / "stepped.mcap"
    return write_log(path, stepped(demo, 30, STEP_NS), "mcap", demo.store)


def test_ingest_reports_the_hour_the_clock_stepped(clock_step: Path, tmp_path: Path) -> None:
    ran = tpi("ingest", "--json", clock_step, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 0, ran.stdout + ran.stderr
    (row,) = json.loads(ran.stdout)
    pauses = [w for w in row["warnings"] if "no stereo frames for" in w]
    assert len(pauses) == 1, row["warnings"]
    assert "no stereo frames for 3600.05 s after 1.45 s" in pauses[0]
    assert "clock step" in pauses[0]
