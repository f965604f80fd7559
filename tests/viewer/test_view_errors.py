"""A log that cannot be shown: ``view --save`` prints one line, writes nothing.

The log is an uncalibrated camera pair as a driver without a calibration file publishes it
(CameraInfo K, P and R all zero), written by mcap's writer. ``view --save`` refused it but
rerun then warned on stderr, at exit, of the recording data nobody read ("Dropping data in
BinaryStreamStorage", with terminal colour codes): two lines. ``ingest`` named no topic.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from tests.commands import tpi, tpi_process
from tests.foreign import (
    CAMERA_INFO,
    SAMPLES,
    STEREO,
    Record,
    rig_records,
    sample_records,
    write_log,
)


@pytest.fixture(scope="module")
def uncalibrated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    demo = sample_records(SAMPLES / "exp1_subj01.mcap")
    demo.records = demo.records[:24]
    out = []
    for r in rig_records(demo, STEREO):
        if r.msgtype == CAMERA_INFO:
            msg = copy.copy(r.msg)
            msg.k, msg.p, msg.r, msg.d = np.zeros(9), np.zeros(12), np.zeros(9), np.zeros(0)
            r = Record(r.topic, r.msgtype, r.log_ns, msg)
        out.append(r)
    return write_log(tmp_path_factory.mktemp("log") / "uncalibrated.mcap", out, "mcap", demo.store)


def test_view_save_of_a_log_it_cannot_show_is_one_line(uncalibrated: Path, tmp_path: Path) -> None:
    out = tmp_path / "review.rrd"
    ran = tpi_process("view", uncalibrated, "--save", out)
    assert ran.returncode == 1
    (line,) = ran.stderr.splitlines()  # no blank line from a progress bar either
    assert line.startswith(f"error: {uncalibrated}: /stereo/")
    assert "CameraInfo has no calibration" in line and "--calibration FILE" in line
    assert list(tmp_path.iterdir()) == []


def test_ingest_names_the_camera_info_topic(uncalibrated: Path, tmp_path: Path) -> None:
    ran = tpi("ingest", uncalibrated, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 1
    assert (
        f"failed: {uncalibrated}: /stereo/left/camera_info: CameraInfo has no calibration"
        in " ".join(ran.stdout.split())
    )
