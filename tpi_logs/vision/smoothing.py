"""The paper's Gaussian RBF smoothing of an extracted path, with its 0.5 px parameter (V-C).

Our reading: the paper takes 0.5 px as the least uncertainty of a marker position (pixel
quantisation: the truth lies within +-0.5 px of the reading) and smooths "with smoothing
parameter 0.5 px", i.e. the smoothed path may move away from each reading by that uncertainty
and no more. So each coordinate of each marker is fitted over time by a Gaussian radial basis
function regression (a Gaussian kernel on the frame index, one centre per frame, on top of a
straight-line trend) whose ridge regularisation is chosen, by bisection, as the strongest that
keeps every residual within 0.5 px. Runs of frames separated by NaN (unfilled gaps) are smoothed
separately; NaN stays NaN.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from tpi_logs.vision.markers import runs

SMOOTHING_PX = 0.5
"""The paper's smoothing parameter: the half-width of the position uncertainty, in pixels."""

KERNEL_FRAMES = 3.0
"""Width (standard deviation) of the Gaussian basis functions in frames (0.15 s at 20 Hz)."""

_MIN_RUN = 4  # shorter runs are left as read: too few frames to tell noise from motion


@lru_cache(maxsize=32)
def _basis(n: int, width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigen-decomposition of the ``n x n`` Gaussian kernel matrix and the trend projector."""
    t = np.arange(n, dtype=np.float64)
    gram = np.exp(-0.5 * ((t[:, None] - t[None, :]) / width) ** 2)
    eigenvalues, eigenvectors = np.linalg.eigh(gram)
    trend = np.column_stack([np.ones(n), t - t.mean()])
    return np.maximum(eigenvalues, 0.0), eigenvectors, trend @ np.linalg.pinv(trend)


def _smooth_run(values: np.ndarray, tolerance: float, width: float) -> np.ndarray:
    """Smooth one NaN-free run ``(n, d)``: the smoothest trend + RBF fit within ``tolerance``."""
    n = values.shape[0]
    eigenvalues, eigenvectors, trend_projector = _basis(n, width)
    trend = trend_projector @ values
    coeffs = eigenvectors.T @ (values - trend)  # (n, d) in the kernel's eigenbasis
    scale = eigenvalues.max()

    def fit(log_lam: float) -> np.ndarray:
        lam = 10.0**log_lam * scale
        return trend + eigenvectors @ ((eigenvalues / (eigenvalues + lam))[:, None] * coeffs)

    lo, hi = -12.0, 12.0  # log10 of the ridge relative to the largest eigenvalue
    if np.abs(fit(hi) - values).max() <= tolerance:
        return fit(hi)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if np.abs(fit(mid) - values).max() > tolerance:
            hi = mid
        else:
            lo = mid
    return fit(lo)


def smooth_path(
    path: np.ndarray, *, smoothing_px: float = SMOOTHING_PX, width: float = KERNEL_FRAMES
) -> np.ndarray:
    """Smoothed copy of a ``(p, d)`` or ``(p, m, d)`` pixel path (see the module docstring)."""
    path = np.asarray(path, dtype=np.float64)
    series = path.reshape(path.shape[0], -1, path.shape[-1])  # (p, m, d)
    out = series.copy()
    for j in range(series.shape[1]):
        ok = np.isfinite(series[:, j]).all(axis=1)
        for start, stop in runs(ok):
            if stop - start >= _MIN_RUN:
                out[start:stop, j] = _smooth_run(series[start:stop, j], smoothing_px, width)
    return out.reshape(path.shape)
