"""Calibrations in the project's conventions (R = I, right P[0,3] = -fx b), for vision tests."""

from __future__ import annotations

import numpy as np

from tpi_logs.template import Calibration


def camera(D: list[float], tx: float = 0.0, fp: float = 190.0) -> Calibration:
    """A 320x240 camera with raw intrinsics K, distortion D and the shared rectified P."""
    K = np.array([[205.0, 0.0, 161.3], [0.0, 204.2, 119.2], [0.0, 0.0, 1.0]])
    P = np.array([[fp, 0.0, 160.0, -fp * tx], [0.0, fp, 120.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    return Calibration(320, 240, K, np.array(D, float), np.eye(3), P)
