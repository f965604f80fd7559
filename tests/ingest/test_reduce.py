"""The pure reduction steps: epipolar consistency and windowed smoothing of long paths."""

from __future__ import annotations

import numpy as np

from tpi_logs.ingest.reduce import SMOOTH_WINDOW, smooth_long, stereo_consistent
from tpi_logs.vision.smoothing import smooth_path


def test_look_alikes_off_the_epipolar_line_are_dropped_in_both_cameras() -> None:
    left = np.array([[[100.0, 50.0], [200.0, 80.0], [150.0, 60.0]]])
    right = np.array([[[90.0, 50.5], [190.0, 95.0], [160.0, 60.0]]])  # ok, off the row, behind
    kept_left, kept_right, dropped = stereo_consistent(left, right)
    assert dropped == 2
    np.testing.assert_array_equal(kept_left[0, 0], left[0, 0])
    assert np.isnan(kept_left[0, 1:]).all() and np.isnan(kept_right[0, 1:]).all()


def test_long_paths_are_smoothed_in_windows_within_the_bound() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(SMOOTH_WINDOW + 300)
    truth = np.stack([100 + 50 * np.sin(t / 40), 80 + 30 * np.cos(t / 25)], axis=1)[:, None]
    noisy = truth + rng.normal(0, 0.3, truth.shape)
    smoothed = smooth_long(noisy)
    assert np.abs(smoothed - noisy).max() <= 0.5 + 1e-9  # the paper's 0.5 px
    assert np.abs(smoothed - truth).mean() < np.abs(noisy - truth).mean()
    short = noisy[:SMOOTH_WINDOW]
    np.testing.assert_array_equal(smooth_long(short), smooth_path(short))
