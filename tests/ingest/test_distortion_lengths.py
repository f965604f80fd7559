"""Distortion coefficient lists of the lengths drivers and calibration files really carry.

A CameraInfo's ``D`` is as long as its driver made it: k1 k2 p1 (3), plumb_bob with k3
dropped (4), rational_polynomial without its k6 (6 or 7) ... OpenCV's pinhole model takes only
4, 5, 8, 12 or 14 coefficients, so such a log failed with OpenCV's assertion text (two lines).
A missing coefficient is a zero one: the lens is the same, and so is the template.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from tests.commands import tpi_process
from tests.foreign import (
    CAMERA_INFO,
    STEREO,
    Record,
    calibrations,
    rig_records,
    ros_yaml,
    write_log,
)
from tests.ingest.conftest import Short, deviation
from tpi_logs.errors import TpiError
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.ingest.calibration import load_calibration


def _with_d(records: list[Record], size: int, model: str) -> list[Record]:
    """``records`` with every CameraInfo's D cut or zero-padded to ``size`` coefficients."""
    out = []
    for r in records:
        if r.msgtype == CAMERA_INFO:
            msg = copy.copy(r.msg)
            d = np.zeros(size)
            n = min(size, len(r.msg.d))
            d[:n] = np.asarray(r.msg.d)[:n]
            msg.d, msg.distortion_model = d, model
            r = Record(r.topic, r.msgtype, r.log_ns, msg)
        out.append(r)
    return out


def test_a_six_coefficient_rational_polynomial_gives_the_same_template(short: Short, tmp_path):
    """The sample's lens (k3 = 0) as rational_polynomial with k4, k5 and no k6: the same lens
    (the demonstration's first 30 frames: the same template at any length)."""
    demo, original = short.source, short.template
    records = _with_d(rig_records(demo, STEREO), 6, "rational_polynomial")
    log = write_log(tmp_path / "six.mcap", records, "mcap", demo.store)
    template = template_of(read_log(log))[0]
    assert deviation(template, original) < 1e-9


def test_more_than_14_coefficients_are_one_line(demo, tmp_path):
    records = rig_records(demo, STEREO)[:12]
    records = _with_d(records, 16, "rational_polynomial")
    for r in records:
        if r.msgtype == CAMERA_INFO:
            r.msg.d[15] = 0.01
    log = write_log(tmp_path / "sixteen.mcap", records, "mcap", demo.store)
    ran = tpi_process("info", log)
    assert ran.returncode == 1
    lines = ran.stdout.strip().splitlines()[-1:] + ran.stderr.strip().splitlines()
    text = "\n".join(lines)
    assert "rational_polynomial distortion with 16 coefficients" in text, ran.stdout + ran.stderr
    assert "Traceback" not in ran.stderr and "Assertion failed" not in ran.stdout + ran.stderr


@pytest.mark.parametrize("size", [3, 6, 7])
def test_calibration_files_with_short_coefficient_lists_load(demo, tmp_path, size):
    cals = calibrations(rig_records(demo, STEREO)[:12])
    paths = []
    for side, cal in cals.items():
        d = np.zeros(size)
        d[: min(size, cal.D.size)] = cal.D[:size]
        model = "plumb_bob" if size < 5 else "rational_polynomial"
        text = ros_yaml(type(cal)(cal.width, cal.height, cal.K, d, cal.R, cal.P, model), side)
        paths.append(tmp_path / f"{side}.yaml")
        paths[-1].write_text(text)
    stereo = load_calibration(paths).stereo
    for side in ("left", "right"):
        D = getattr(stereo, side).D
        assert D.size in (4, 5, 8) and D.size >= size
        np.testing.assert_array_equal(D[:size], cals[side].D[:size].tolist() + [0] * (size - 5))
        assert not D[size:].any()


def test_a_calibration_file_with_16_coefficients_is_named(demo, tmp_path):
    cal = calibrations(rig_records(demo, STEREO)[:12])["left"]
    d = np.full(16, 0.001)
    path = tmp_path / "left.yaml"
    path.write_text(
        ros_yaml(type(cal)(cal.width, cal.height, cal.K, d, cal.R, cal.P, "plumb_bob"), "left")
    )
    with pytest.raises(TpiError, match="plumb_bob distortion with 16 coefficients"):
        load_calibration([path, path])
