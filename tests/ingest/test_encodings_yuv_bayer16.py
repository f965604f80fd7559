"""Encodings of USB (V4L2) and machine-vision cameras: 4:2:2 YUV and 16-bit Bayer.

``usb_cam`` and other V4L2 drivers publish what the camera sends, ``yuv422_yuy2`` (``yuyv``) or
``yuv422`` (``uyvy``); industrial cameras publish ``bayer_*16``. The frames are packed by
``tests/foreign.py`` with numpy (BT.601 video range, chroma averaged over each pixel pair, not
OpenCV), the log written with mcap's own writer.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from tests.commands import tpi
from tests.foreign import SAMPLES, STEREO, build, encode
from tests.ingest.conftest import assert_near_the_original
from tpi_logs.errors import LogError
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.logs import decode

YUV_PX = 0.01
"""How much worse (px, median) than the colour original a 4:2:2 template may be: the chroma of
each pixel pair is shared, which moves a marker edge by a fraction of a pixel (measured:
median 0.0710 px against the original's 0.0687, 95th percentile 0.431 against 0.432)."""


def image(pixels: np.ndarray, encoding: str) -> SimpleNamespace:
    h, w = pixels.shape[:2]
    data = np.ascontiguousarray(pixels).reshape(h, -1).view(np.uint8)
    return SimpleNamespace(
        encoding=encoding, height=h, width=w, step=data.shape[1], is_bigendian=0, data=data.ravel()
    )


@pytest.mark.parametrize("encoding", ["yuv422", "uyvy", "yuv422_yuy2", "yuyv"])
def test_yuv422_frames_decode_to_their_colours(encoding: str) -> None:
    """Each pixel pair of one colour: 4:2:2 then holds it exactly, up to rounding (1 level)."""
    rgb = np.random.default_rng(7).integers(0, 256, (6, 8, 3), dtype=np.uint8)
    rgb = np.repeat(rgb[:, ::2], 2, axis=1)
    packed, _ = encode(rgb, encoding)
    got = decode.image_rgb(image(packed, encoding), "t")
    assert got.shape == rgb.shape
    assert np.abs(got.astype(int) - rgb).max() <= 1


def test_yuv422_orders_are_not_confused() -> None:
    """UYVY bytes read as YUYV give other colours: the two names are not aliases."""
    rgb = np.repeat(np.random.default_rng(3).integers(0, 256, (4, 4, 3), np.uint8), 2, axis=1)
    packed, _ = encode(rgb, "yuv422")
    wrong = decode.image_rgb(image(packed, "yuv422_yuy2"), "t")
    assert np.abs(wrong.astype(int) - rgb).max() > 20


def test_yuv422_of_odd_width_is_named() -> None:
    msg = SimpleNamespace(
        encoding="yuv422", height=2, width=3, step=6, is_bigendian=0, data=np.zeros(12, np.uint8)
    )
    with pytest.raises(LogError, match="yuv422 image of odd width 3"):
        decode.image_rgb(msg, "t")


@pytest.mark.parametrize("pattern", ["rggb", "bggr", "gbrg", "grbg"])
def test_16_bit_bayer_reads_as_its_8_bit_mosaic(pattern: str) -> None:
    rgb = np.random.default_rng(5).integers(0, 256, (8, 10, 3), dtype=np.uint8)
    mosaic, _ = encode(rgb, f"bayer_{pattern}8")
    wide = mosaic.astype("<u2") * 256 + 0x5A  # 16 bit, low bits set: only the high byte counts
    got = decode.image_rgb(image(wide, f"bayer_{pattern}16"), "t")
    np.testing.assert_array_equal(got, decode.image_rgb(image(mosaic, f"bayer_{pattern}8"), "t"))


def test_a_usb_camera_yuyv_log_ingests_near_the_colour_original(demo, original, tmp_path):
    log = build(tmp_path / "usb_cam.mcap", demo, STEREO.with_encoding("yuv422_yuy2"))
    ran = tpi("info", log)
    assert ran.returncode == 0, ran.stderr
    assert "ingest will succeed" in ran.stdout
    template = template_of(read_log(log))[0]
    truth = SAMPLES / "exp1_subj01.mcap"  # the same cameras and scene, with its ground truth
    assert_near_the_original(template, original, truth, YUV_PX)
