"""Stereo calibrations saved by OpenCV's ``cv2.FileStorage``.

A researcher who calibrates with OpenCV (``cv2.stereoCalibrate``, or the ``stereo_calib``
sample) saves ``K1 D1 K2 D2 R T`` (the sample: ``M1 D1 M2 D2`` in intrinsics.yml, ``R T ...`` in
extrinsics.yml) as ``!!opencv-matrix`` YAML. ``--calibration`` refused every such file as
"not YAML (could not determine a constructor for the tag ...opencv-matrix)". ``R, T`` map
camera-1 points into camera 2, as Kalibr's ``T_cn_cnm1`` maps cam0 into cam1, so the pair is
rectified the same way: the files here, written by OpenCV's own FileStorage, must give the
camchain's calibration of the same numbers.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.foreign import SideCalibration, kalibr_camchain
from tpi_logs.errors import TpiError
from tpi_logs.ingest.calibration import load_calibration

K1 = np.array([[205.0, 0, 161.3], [0, 204.2, 119.2], [0, 0, 1]])
K2 = np.array([[203.1, 0, 158.7], [0, 202.6, 121.1], [0, 0, 1]])
D1 = np.array([-0.26, 0.065, 4e-4, -3e-4, 0.0])
D2 = np.array([-0.25, 0.06, -3e-4, 5e-4, 0.0])
BASELINE = 0.068


def storage(path: Path, values: dict[str, object]) -> Path:
    """``values`` written by OpenCV's FileStorage (matrices as ``!!opencv-matrix``)."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for name, value in values.items():
        fs.write(name, value)
    fs.release()
    return path


def extrinsics() -> dict[str, object]:
    return {"R": np.eye(3), "T": np.array([[-BASELINE], [0.0], [0.0]])}


def camchain(tmp_path: Path) -> Path:
    sides = [
        SideCalibration(320, 240, K, D, np.eye(3), np.zeros((3, 4)), "plumb_bob")
        for K, D in ((K1, D1), (K2, D2))
    ]
    path = tmp_path / "camchain.yaml"
    path.write_text(kalibr_camchain(*sides, ["/cam0/image_raw", "/cam1/image_raw"], BASELINE))
    return path


def assert_same(files, reference) -> None:
    for cam in ("left", "right"):
        got, want = files.stereo.camera(cam), reference.stereo.camera(cam)
        assert (got.width, got.height, got.distortion_model) == (320, 240, "plumb_bob")
        for name in ("K", "D", "R", "P"):
            np.testing.assert_allclose(getattr(got, name), getattr(want, name), atol=1e-12)


def test_one_file_of_stereo_calibrate_s_results_is_the_camchain_s_pair(tmp_path: Path) -> None:
    path = storage(
        tmp_path / "stereo.yml",
        {"image_width": 320, "image_height": 240, "K1": K1, "D1": D1, "K2": K2, "D2": D2,
         **extrinsics()},
    )  # fmt: skip
    files = load_calibration([path])
    assert_same(files, load_calibration([camchain(tmp_path)]))
    assert files.stereo.baseline == pytest.approx(BASELINE)
    assert files.sources == (str(path),)


def test_the_stereo_calib_sample_s_two_files_are_read_together(tmp_path: Path) -> None:
    intrinsics = storage(
        tmp_path / "intrinsics.yml",
        {"image_width": 320, "image_height": 240, "M1": K1, "D1": D1, "M2": K2, "D2": D2},
    )
    outside = storage(tmp_path / "extrinsics.yml", extrinsics())
    files = load_calibration([intrinsics, outside])
    assert_same(files, load_calibration([camchain(tmp_path)]))


def test_without_an_image_size_it_says_what_to_add(tmp_path: Path) -> None:
    path = storage(
        tmp_path / "stereo.yml", {"K1": K1, "D1": D1, "K2": K2, "D2": D2, **extrinsics()}
    )
    with pytest.raises(TpiError) as raised:
        load_calibration([path])
    assert str(raised.value) == (
        f"{path}: an OpenCV stereo calibration without the image size: add image_width and "
        "image_height (pixels) to it"
    )
