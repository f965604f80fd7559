"""The data model's small shared rules: camera lookup and which marker is the path."""

from __future__ import annotations

import numpy as np
import pytest

from tpi_logs.template import MARKERS, Calibration, StereoCalibration, hand_index


def _rig() -> StereoCalibration:
    K, P = np.eye(3), np.hstack([np.eye(3), np.zeros((3, 1))])
    right_P = P.copy()
    right_P[0, 3] = -0.068
    return StereoCalibration(
        Calibration(320, 240, K, np.zeros(5), np.eye(3), P, frame_id="l"),
        Calibration(320, 240, K, np.zeros(5), np.eye(3), right_P, frame_id="r"),
    )


def test_cameras_by_name() -> None:
    rig = _rig()
    assert rig.camera("left") is rig.left and rig.camera("right") is rig.right
    assert list(rig.cameras) == ["left", "right"] and rig.cameras["right"] is rig.right
    with pytest.raises(KeyError, match="no camera 'centre'"):
        rig.camera("centre")


def test_the_path_marker_is_the_hand_else_the_last() -> None:
    assert hand_index(MARKERS) == 3
    assert hand_index(("hand", "elbow", "shoulder")) == 0
    assert hand_index(("a", "b")) == 1
