"""Frames of a camera node that publishes OpenCV images without naming their channels.

``cv_bridge``'s ``cv2_to_imgmsg(frame)`` without an encoding (the default "passthrough") names
an OpenCV frame by its type: ``8UC3`` for the BGR frame ``cv2.VideoCapture`` gives, ``8UC4``
for BGRA. A researcher's own camera node often does just that; cv_bridge, image_view and
Foxglove show such frames as BGR. Ingest refused them ("image encoding '8UC3' not supported").
The logs are written by mcap's own writer.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from tests.foreign import IMAGE, STEREO, Record, Source, encode, rig_records, write_log
from tests.ingest.conftest import Short, deviation
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.logs import decode

from .test_encodings import RGB, image


def renamed(records: list[Record], encoding: str) -> list[Record]:
    """``records`` with every ``Image``'s encoding field set to ``encoding`` (same bytes)."""
    out = []
    for r in records:
        if r.msgtype == IMAGE:
            msg = copy.copy(r.msg)
            msg.encoding = encoding
            r = Record(r.topic, r.msgtype, r.log_ns, msg)
        out.append(r)
    return out


@pytest.mark.parametrize(("opencv", "named"), [("8UC3", "bgr8"), ("8UC4", "bgra8")])
def test_opencv_frames_are_read_as_bgr(opencv: str, named: str) -> None:
    pixels, _ = encode(RGB, named)
    np.testing.assert_array_equal(decode.image_rgb(image(pixels, opencv), "t"), RGB)
    assert not decode.is_mono(opencv)


def test_a_log_of_8uc3_frames_makes_the_bgr8_log_s_template(short: Short, tmp_path: Path) -> None:
    source: Source = short.source
    records = renamed(rig_records(source, STEREO.with_encoding("bgr8")), "8UC3")
    log = write_log(tmp_path / "opencv.mcap", records, "mcap", source.store)
    template, _ = template_of(read_log(log))
    assert deviation(template, short.template) < 1e-9
