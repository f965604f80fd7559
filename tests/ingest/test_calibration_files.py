"""Calibration files: ROS camera_calibration YAML, Kalibr camchains, and their one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.foreign import SideCalibration, kalibr_camchain, ros_yaml
from tpi_logs.errors import LogError, TpiError
from tpi_logs.ingest.calibration import load_calibration
from tpi_logs.ingest.config import load_config
from tpi_logs.vision.stereo import project, triangulate

K = np.array([[205.0, 0, 161.3], [0, 204.2, 119.2], [0, 0, 1]])
D = np.array([-0.26, 0.065, 4e-4, -3e-4, 0.0])


def side(model: str = "plumb_bob", tx: float = 0.0) -> SideCalibration:
    P = np.array([[190.0, 0, 160, tx], [0, 190.0, 120, 0], [0, 0, 1, 0]])
    d = np.array([-0.05, 0.01, 0.0, 0.0]) if model == "equidistant" else D
    return SideCalibration(320, 240, K, d, np.eye(3), P, model)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("model", ["plumb_bob", "equidistant"])
def test_a_camchain_gives_a_rectified_pair_that_triangulates_exactly(model, tmp_path) -> None:
    chain = kalibr_camchain(side(model), side(model), ["/cam0/image_raw", "/cam1/image_raw"], 0.1)
    files = load_calibration([write(tmp_path, "camchain.yaml", chain)])
    stereo = files.stereo
    assert files.topics == {"left": "/cam0/image_raw", "right": "/cam1/image_raw"}
    assert stereo.left.distortion_model == model
    assert stereo.baseline == pytest.approx(0.1)
    points = np.array([[0.05, -0.02, 0.5], [-0.1, 0.08, 0.9]])
    px = {c: project(points, getattr(stereo, c)) for c in ("left", "right")}
    np.testing.assert_allclose(px["left"][:, 1], px["right"][:, 1], atol=1e-9)  # rectified
    np.testing.assert_allclose(triangulate(px["left"], px["right"], stereo)[0], points, atol=1e-9)


def test_ros_yaml_files_are_read_as_given_and_ordered_by_camera_name(tmp_path) -> None:
    right = write(tmp_path, "r.yaml", ros_yaml(side(tx=-19.0), "stereo_right"))
    left = write(tmp_path, "l.yaml", ros_yaml(side(), "stereo_left"))
    stereo = load_calibration([right, left]).stereo
    assert stereo.baseline == pytest.approx(0.1)
    np.testing.assert_array_equal(stereo.left.K, K)
    np.testing.assert_array_equal(stereo.right.D, D)


@pytest.mark.parametrize(
    ("texts", "problem"),
    [
        ({"a.yaml": ros_yaml(side(), "left")}, "pass both cameras' files"),
        ({"a.yaml": "just: text\n"}, "neither a Kalibr camchain nor a ROS calibration"),
        ({"a.yaml": "cam0: [1, 2\n"}, "not YAML"),
        (
            {"l.yaml": ros_yaml(side(), "left"), "r.yaml": ros_yaml(side(), "right")},
            "zero baseline",
        ),
        (
            {"l.yaml": ros_yaml(side(), "left"), "r.yaml": ros_yaml(side(tx=19.0), "right")},
            "wrong-signed baseline",
        ),
        ({"c.yaml": kalibr_camchain(side(), side(), ["/a", "/b"], 0.0)}, "zero baseline"),
        (
            {"c.yaml": kalibr_camchain(side(), side(), ["/a", "/b"], 0.1).replace("radtan", "fov")},
            "distortion model 'fov' is not radtan or equidistant",
        ),
        (
            {
                "c.yaml": kalibr_camchain(side(), side(), ["/a", "/b"], 0.1).replace(
                    "pinhole", "omni"
                )
            },
            "camera model 'omni' not supported",
        ),
    ],
)
def test_bad_calibration_files_are_one_line_errors(texts, problem, tmp_path) -> None:
    paths = [write(tmp_path, name, text) for name, text in texts.items()]
    with pytest.raises((TpiError, LogError), match=problem) as caught:
        load_calibration(paths)
    assert "\n" not in str(caught.value)


def test_a_missing_file_is_named(tmp_path) -> None:
    with pytest.raises(TpiError, match=r"nope.yaml: calibration file not found"):
        load_calibration([tmp_path / "nope.yaml"])


def test_the_config_names_calibration_files_relative_to_itself(tmp_path) -> None:
    (tmp_path / "rig").mkdir()
    config = write(tmp_path / "rig", "rig.toml", '[calibration]\nfiles = ["camchain.yaml"]\n')
    loaded = load_config(config)
    assert loaded.overrides.calibration == (str(tmp_path / "rig" / "camchain.yaml"),)
    with pytest.raises(TpiError, match=r"unknown key\(s\) in \[calibration\]: file"):
        load_config(write(tmp_path, "bad.toml", '[calibration]\nfile = "x.yaml"\n'))
