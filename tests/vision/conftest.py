"""Calibrations for the vision tests, in the project's conventions (R = I, right P[0,3] = -fx b)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.factories import camera
from tpi_logs.template import Calibration, StereoCalibration


@pytest.fixture
def fisheye_like() -> Calibration:
    """Strong barrel distortion, stronger than the sample rig's (k1 = -0.26)."""
    return camera([-0.33, 0.12, 1e-3, -8e-4, 0.0])


@pytest.fixture
def rig() -> StereoCalibration:
    """A parallel stereo pair with a 6.8 cm baseline."""
    return StereoCalibration(
        camera([-0.26, 0.065, 4e-4, -3e-4, 0.0]), camera([-0.25, 0.06, -3e-4, 5e-4, 0.0], 0.068)
    )


@pytest.fixture
def pinhole() -> Calibration:
    """No distortion and P = K, so raw and rectified pixels coincide."""
    K = np.array([[200.0, 0.0, 160.0], [0.0, 200.0, 120.0], [0.0, 0.0, 1.0]])
    return Calibration(320, 240, K, np.zeros(5), np.eye(3), np.hstack([K, np.zeros((3, 1))]))
