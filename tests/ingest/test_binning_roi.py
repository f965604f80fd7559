"""CameraInfo of a binned or region-of-interest camera (REP 104) reads as the image it sent.

Machine-vision drivers (FLIR Spinnaker, Basler, Allied Vision) calibrate the full sensor and
publish the image binned and/or cropped, saying so in ``binning_x/y`` and ``roi``. The log here
holds the sample's own 320x240 frames with the CameraInfo such a driver writes for them (a
sensor twice the size binned 2x2; a larger sensor cropped; both), written by mcap's writer. It
was refused ("320x240 images but CameraInfo says 640x480"); the calibration of the delivered
image is exact, so the template is the sample's.
"""

from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np
import pytest

from tests.foreign import CAMERA_INFO, STEREO, Record, rig_records, write_log
from tests.ingest.conftest import Short, deviation
from tpi_logs.errors import LogError
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.logs import decode


def sensor_info(store, msg, binning: int, offset: tuple[int, int], margin: tuple[int, int]):
    """``msg`` (a CameraInfo of the delivered image) as the driver of a sensor writes it: the
    image is the sensor's region at ``offset`` (full-resolution pixels) binned ``binning``x,
    the sensor ``margin`` full-resolution pixels larger than that region on each axis."""
    out = copy.copy(msg)
    b, (x0, y0) = binning, offset
    K = np.array(msg.k, np.float64).reshape(3, 3)
    P = np.array(msg.p, np.float64).reshape(3, 4)
    for M in (K, P):
        M[:2] *= b
        M[0, 2] += (b - 1) / 2 + x0
        M[1, 2] += (b - 1) / 2 + y0
    w, h = int(msg.width) * b, int(msg.height) * b
    out.k, out.p = K.reshape(-1), P.reshape(-1)
    out.width, out.height = w + margin[0], h + margin[1]
    out.binning_x = out.binning_y = b
    roi = store.types["sensor_msgs/msg/RegionOfInterest"]
    cropped = offset != (0, 0) or margin != (0, 0)
    out.roi = roi(x0, y0, h if cropped else 0, w if cropped else 0, False)
    return out


def _rig(demo, binning, offset, margin) -> list[Record]:
    out = []
    for r in rig_records(demo, STEREO):
        if r.msgtype == CAMERA_INFO:
            r = Record(
                r.topic,
                r.msgtype,
                r.log_ns,
                sensor_info(demo.store, r.msg, binning, offset, margin),
            )
        out.append(r)
    return out


@pytest.mark.parametrize(
    ("binning", "offset", "margin"),
    [(2, (0, 0), (0, 0)), (2, (80, 60), (160, 120))],
    ids=["binned 2x2", "cropped and binned"],
)
def test_a_binned_or_cropped_camera_gives_the_sample_template(
    short: Short, tmp_path, binning, offset, margin
):
    """The demonstration's first 30 frames (``short``): the same template at any length."""
    demo, original = short.source, short.template
    log = write_log(
        tmp_path / "binned.mcap", _rig(demo, binning, offset, margin), "mcap", demo.store
    )
    template = template_of(read_log(log))[0]
    assert deviation(template, original) < 1e-9
    cal = template.scene.calibration.left
    assert (cal.width, cal.height) == (320, 240)


def _info(**fields) -> SimpleNamespace:
    K = [200.0, 0, 160, 0, 200, 120, 0, 0, 1]
    base = dict(
        k=K, p=[200.0, 0, 160, 0, 0, 200, 120, 0, 0, 0, 1, 0], r=[1.0, 0, 0, 0, 1, 0, 0, 0, 1],
        d=[0.0] * 5, width=320, height=240, distortion_model="plumb_bob",
        header=SimpleNamespace(frame_id="cam"), binning_x=0, binning_y=0,
        roi=SimpleNamespace(x_offset=0, y_offset=0, width=0, height=0),
    )  # fmt: skip
    base.update(fields)
    return SimpleNamespace(**base)


def test_a_region_of_interest_beyond_the_sensor_is_named() -> None:
    roi = SimpleNamespace(x_offset=100, y_offset=0, width=300, height=240)
    with pytest.raises(LogError, match=r"region of interest 300x240\+100\+0 exceeds 320x240"):
        decode.calibration(_info(roi=roi), "/cam/camera_info")


def test_an_unbinned_full_sensor_camera_info_is_read_as_given() -> None:
    full = SimpleNamespace(x_offset=0, y_offset=0, width=320, height=240)
    for info in (_info(), _info(binning_x=1, binning_y=1, roi=full)):
        cal = decode.calibration(info, "t")
        np.testing.assert_array_equal(cal.K.ravel(), info.k)
        assert (cal.width, cal.height) == (320, 240)
