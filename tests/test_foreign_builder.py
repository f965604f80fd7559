"""The foreign-log builder writes what it claims, read back by mcap's and rosbags' readers."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from tests.foreign import (
    SAMPLES,
    STEREO,
    ZED,
    build,
    encode,
    first_frames,
    rig_records,
    sample_records,
    write_log,
)


@pytest.fixture(scope="module")
def source():
    """The committed task log's first two stereo frames: the tests read the first one back."""
    return first_frames(sample_records(SAMPLES / "task_exp1_subj01.mcap"), 2)


def _first_jpeg(source, side):
    rec = next(r for r in source.records if r.topic == f"/stereo/{side}/image_raw/compressed")
    return cv2.imdecode(np.frombuffer(bytes(rec.msg.data), np.uint8), cv2.IMREAD_COLOR)[..., ::-1]


def test_bgra8_zed_bag_holds_the_sample_pixels(source, tmp_path):
    path = write_log(tmp_path / "zed", rig_records(source, ZED), "ros2", source.store)
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic.endswith("left/image_rect_color")]
        _, _, raw = next(reader.messages(connections=conns))
        msg = reader.deserialize(raw, conns[0].msgtype)
    assert msg.encoding == "bgra8"
    pixels = np.asarray(msg.data).reshape(msg.height, msg.width, 4)
    np.testing.assert_array_equal(pixels[..., 2::-1], _first_jpeg(source, "left"))
    assert (pixels[..., 3] == 255).all()


def test_scaled_mcap_scales_pixels_and_intrinsics(source, tmp_path):
    path = build(tmp_path / "big.mcap", source, replace(STEREO, scale=2))
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        seen = {c.topic for c in reader.get_summary().channels.values()}
    assert seen == {
        "/stereo/left/image_raw",
        "/stereo/right/image_raw",
        "/stereo/left/camera_info",
        "/stereo/right/camera_info",
        "/tpi/demo_info",
    }
    records = rig_records(source, replace(STEREO, scale=2))
    image = next(r.msg for r in records if r.topic == "/stereo/left/image_raw")
    pixels = np.asarray(image.data).reshape(image.height, image.width, 3)
    small = _first_jpeg(source, "left")  # each pixel a 2 x 2 block, exactly
    np.testing.assert_array_equal(pixels, np.repeat(np.repeat(small, 2, axis=0), 2, axis=1))
    infos = [r.msg for r in records if r.topic.endswith("right/camera_info")]
    orig = next(r.msg for r in source.records if r.topic.endswith("right/camera_info"))
    assert infos[0].width == 2 * orig.width
    assert infos[0].p[3] == pytest.approx(2 * orig.p[3])
    assert infos[0].k[2] == pytest.approx(2 * orig.k[2] + 0.5)


@pytest.mark.parametrize("pattern", ["rggb", "bggr", "gbrg", "grbg"])
def test_bayer_mosaic_is_what_opencv_demosaics(pattern):
    rgb = np.random.default_rng(0).integers(0, 256, (6, 8, 3), dtype=np.uint8)
    mosaic, _ = encode(rgb, f"bayer_{pattern}8")
    letters = {(0, 0): pattern[0], (0, 1): pattern[1], (1, 0): pattern[2], (1, 1): pattern[3]}
    for (dy, dx), letter in letters.items():
        np.testing.assert_array_equal(mosaic[dy::2, dx::2], rgb[dy::2, dx::2, "rgb".index(letter)])
