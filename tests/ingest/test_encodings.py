"""Image encodings as drivers write them, decoded to RGB; grey frames are recognised."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from tests.foreign import encode
from tpi_logs.errors import LogError
from tpi_logs.logs import decode

RGB = np.random.default_rng(1).integers(0, 256, (12, 16, 3), dtype=np.uint8)


def image(pixels: np.ndarray, encoding: str, bigendian: bool = False) -> SimpleNamespace:
    h = pixels.shape[0]
    data = pixels.reshape(h, -1).view(np.uint8)
    if bigendian:
        data = pixels.astype(">u2").reshape(h, -1).view(np.uint8)
    return SimpleNamespace(
        encoding=encoding,
        height=h,
        width=pixels.shape[1],
        step=data.shape[1],
        is_bigendian=int(bigendian),
        data=data.reshape(-1),
    )


@pytest.mark.parametrize("encoding", ["rgb8", "bgr8", "rgba8", "bgra8", "rgb16", "bgr16"])
def test_colour_encodings_give_the_pixels_back(encoding) -> None:
    pixels, _ = encode(RGB, encoding)
    np.testing.assert_array_equal(decode.image_rgb(image(pixels, encoding), "t"), RGB)


def test_big_endian_16_bit_frames_are_read_as_such() -> None:
    pixels, _ = encode(RGB, "rgb16")
    np.testing.assert_array_equal(decode.image_rgb(image(pixels, "rgb16", True), "t"), RGB)


@pytest.mark.parametrize("pattern", ["rggb", "bggr", "gbrg", "grbg"])
def test_bayer_patterns_demosaic_a_smooth_image_exactly_inside(pattern) -> None:
    y, x = np.mgrid[0:24, 0:32]
    smooth = np.stack([x * 6, y * 8, (x + y) * 3], axis=2).astype(np.uint8)
    mosaic, _ = encode(smooth, f"bayer_{pattern}8")
    got = decode.image_rgb(image(mosaic, f"bayer_{pattern}8"), "t")
    np.testing.assert_array_equal(got[2:-2, 2:-2], smooth[2:-2, 2:-2])


@pytest.mark.parametrize(
    ("encoding", "grey"),
    [
        ("mono8", True),
        ("mono16", True),
        ("compressed:mono8; jpeg compressed mono8", True),
        ("compressed:rgb8; jpeg compressed bgr8", False),
        ("compressed:jpeg", False),
        ("bgra8", False),
    ],
)
def test_grey_is_told_by_the_encoding(encoding, grey) -> None:
    assert decode.is_mono(encoding) is grey


def test_a_short_16_bit_frame_is_refused() -> None:
    pixels, _ = encode(RGB, "bgr16")
    msg = image(pixels, "bgr16")
    msg.data = msg.data[:-10]
    with pytest.raises(LogError, match="does not hold 16x12 bgr16"):
        decode.image_rgb(msg, "t")
