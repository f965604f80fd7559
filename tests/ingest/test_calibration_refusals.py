"""``--calibration``'s refusals list every form it takes, the OpenCV two-file form among them.

The OpenCV files are written by OpenCV's own ``cv2.FileStorage``: the ``stereo_calib`` sample's
pair (``intrinsics.yml``: M1 D1 M2 D2; ``extrinsics.yml``: R T). Given one half, another file
beside a half, an unknown file or the wrong number of files, the one-line refusal names the
file and lists the forms, so the user learns of the two-file form from the message alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.commands import tpi
from tests.foreign import SideCalibration, ros_yaml
from tests.ingest.test_opencv_calibration import storage  # cv2.FileStorage's writer
from tpi_logs.errors import TpiError
from tpi_logs.ingest.calibration import load_calibration

K = np.array([[205.0, 0, 160.0], [0, 205.0, 120.0], [0, 0, 1]])
D = np.array([-0.26, 0.065, 4e-4, -3e-4, 0.0])
TWO_FILE_FORM = (
    "or two (the stereo_calib sample's intrinsics.yml with M1 D1 M2 D2 and extrinsics.yml with R T)"
)


@pytest.fixture
def halves(tmp_path: Path) -> tuple[Path, Path]:
    intrinsics = storage(
        tmp_path / "intrinsics.yml",
        {"image_width": 320, "image_height": 240, "M1": K, "D1": D, "M2": K, "D2": D},
    )
    extrinsics = storage(
        tmp_path / "extrinsics.yml", {"R": np.eye(3), "T": np.array([[-0.068], [0.0], [0.0]])}
    )
    return intrinsics, extrinsics


def refusal(paths: list[Path]) -> str:
    with pytest.raises(TpiError) as refused:
        load_calibration(paths)
    text = str(refused.value)
    assert "\n" not in text
    return text


def test_one_half_of_the_two_file_form_names_the_other(halves: tuple[Path, Path]) -> None:
    intrinsics, _ = halves
    text = refusal([intrinsics])
    assert text.startswith(f"{intrinsics}: an OpenCV stereo calibration without R")
    assert "pass both: --calibration intrinsics.yml --calibration extrinsics.yml" in text


def test_a_file_beside_one_half_is_named_as_not_its_other_half(
    halves: tuple[Path, Path], tmp_path: Path
) -> None:
    intrinsics, _ = halves
    other = tmp_path / "notes.yaml"
    other.write_text("camera: left\n")
    for paths in ([intrinsics, other], [other, intrinsics]):
        text = refusal(paths)
        assert text.startswith(f"{other}: not the other half of the OpenCV stereo calibration")
        assert TWO_FILE_FORM in text


def test_an_unknown_file_and_a_wrong_count_list_every_form(
    halves: tuple[Path, Path], tmp_path: Path
) -> None:
    unknown = tmp_path / "a.yaml"
    unknown.write_text("just: text\n")
    first = refusal([unknown])
    assert (
        "neither a Kalibr camchain nor a ROS calibration nor an OpenCV stereo calibration" in first
    )
    for text in (first, refusal([*halves, unknown])):
        assert "one Kalibr camchain (cam0, cam1)" in text
        assert "one OpenCV cv2.FileStorage stereo calibration (K1 D1 K2 D2 R T" in text
        assert TWO_FILE_FORM in text
        assert "two ROS camera_calibration YAML files, left then right" in text


def test_ingest_says_it_in_one_line(halves: tuple[Path, Path], tmp_path: Path) -> None:
    intrinsics, _ = halves
    log = Path(__file__).resolve().parents[2] / "sample_logs" / "exp1_subj01.mcap"
    done = tpi("ingest", "--store", tmp_path / "s.db", "--calibration", intrinsics, log)
    assert done.returncode != 0
    out = " ".join((done.stdout + done.stderr).split())
    assert "pass both: --calibration intrinsics.yml --calibration extrinsics.yml" in out
    assert "Traceback" not in done.stdout + done.stderr
    assert not (tmp_path / "s.db").exists()


def test_two_ros_files_given_the_other_way_round_are_told_so_and_read_swapped(
    tmp_path: Path,
) -> None:
    """camera_calibration's files of a pair, passed right camera first: the second file's P[0,3]
    is +fx * baseline (it sits left of the first). The refusal says to swap the files; swapped,
    they are the pair (the first file's offset moved onto the second camera's P)."""
    P = np.array([[190.0, 0, 160, 0.0], [0, 190.0, 120, 0], [0, 0, 1, 0]])
    first, second = P.copy(), P.copy()
    second[0, 3] = 190.0 * 0.068
    paths = []
    for name, proj in (("cam_a", first), ("cam_b", second)):
        paths.append(tmp_path / f"{name}.yaml")
        paths[-1].write_text(
            ros_yaml(SideCalibration(320, 240, K, D, np.eye(3), proj, "plumb_bob"), name)
        )
    text = refusal(paths)
    assert "wrong-signed baseline" in text
    assert "the files are given the other way round (pass the other camera's file first)" in text
    files = load_calibration(paths[::-1])
    assert files.stereo.baseline == pytest.approx(0.068)
    np.testing.assert_array_equal(files.stereo.left.P[:, 3], 0.0)
