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

SMOOTHING_PX = 0.5
"""The paper's smoothing parameter: the half-width of the position uncertainty, in pixels."""

KERNEL_FRAMES = 3.0
"""Width (standard deviation) of the Gaussian basis functions in frames (0.15 s at 20 Hz)."""

_MIN_RUN = 4  # shorter runs are left as read: too few frames to tell noise from motion
_SERIAL_PRODUCT = 2**18  # OpenBLAS runs a product of m n k below this on one thread


@lru_cache(maxsize=32)
def _basis(n: int, width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigen-decomposition of the ``n x n`` Gaussian kernel matrix and the trend projector."""
    t = np.arange(n, dtype=np.float64)
    gram = np.exp(-0.5 * ((t[:, None] - t[None, :]) / width) ** 2)
    eigenvalues, eigenvectors = np.linalg.eigh(gram)
    trend = np.column_stack([np.ones(n), t - t.mean()])
    return np.maximum(eigenvalues, 0.0), eigenvectors, trend @ np.linalg.pinv(trend)


def _times(matrix: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """``matrix @ columns`` in blocks of columns small enough for OpenBLAS to run serially
    (m n k <= 2**18): its threads cost more than they save here, most of all next to the
    study's worker processes."""
    step = max(1, _SERIAL_PRODUCT // matrix.shape[0] ** 2)
    if columns.shape[1] <= step:
        return matrix @ columns
    return np.hstack([matrix @ columns[:, i : i + step] for i in range(0, columns.shape[1], step)])


def _smooth_runs(values: np.ndarray, tolerance: float, width: float) -> np.ndarray:
    """Smooth ``b`` NaN-free runs of one length at once, ``(n, b, d)``: per run, the smoothest
    trend + RBF fit within ``tolerance``, its ridge found by a bisection run for all in step."""
    n, b, d = values.shape
    eigenvalues, eigenvectors, trend_projector = _basis(n, width)
    flat = values.reshape(n, b * d)  # the runs side by side: one matrix product serves them all
    trend = _times(trend_projector, flat)
    coeffs = _times(eigenvectors.T, flat - trend).reshape(n, b, d)  # in the kernel's eigenbasis
    scale = eigenvalues.max()

    def fit(log_lam: np.ndarray) -> np.ndarray:
        lam = 10.0**log_lam * scale  # (b,): one ridge per run
        shrink = eigenvalues[:, None] / (eigenvalues[:, None] + lam[None, :])  # (n, b)
        return trend + _times(eigenvectors, (shrink[:, :, None] * coeffs).reshape(n, b * d))

    def too_far(fitted: np.ndarray) -> np.ndarray:
        return np.abs(fitted - flat).max(axis=0).reshape(b, d).max(axis=1) > tolerance

    lo, hi = np.full(b, -12.0), np.full(b, 12.0)  # log10 of the ridge relative to the largest
    smoothest = ~too_far(fit(hi))  # these runs take the strongest ridge tried
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        bad = too_far(fit(mid))
        hi, lo = np.where(bad, mid, hi), np.where(bad, lo, mid)
    return fit(np.where(smoothest, 12.0, lo)).reshape(n, b, d)


def smooth_path(
    path: np.ndarray, *, smoothing_px: float = SMOOTHING_PX, width: float = KERNEL_FRAMES
) -> np.ndarray:
    """Smoothed copy of a ``(p, d)`` or ``(p, m, d)`` pixel path (see the module docstring).

    Every NaN-free run of every column is smoothed on its own; runs of one length share the
    kernel's eigenbasis and are smoothed together (``_smooth_runs``), which is what makes many
    NaN-padded plans in one call cheap."""
    path = np.asarray(path, dtype=np.float64)
    series = path.reshape(path.shape[0], -1, path.shape[-1])  # (p, m, d)
    out = series.copy()
    ok = np.isfinite(series).all(axis=2).astype(np.int8)  # (p, m)
    edges = np.diff(np.pad(ok, ((1, 1), (0, 0))), axis=0).T  # (m, p + 1): column by column
    columns, starts = np.nonzero(edges == 1)
    lengths = np.nonzero(edges == -1)[1] - starts  # stops pair with starts in the same order
    for n in np.unique(lengths[lengths >= _MIN_RUN]):
        run = lengths == n
        frames = starts[run][None, :] + np.arange(n)[:, None]  # (n, b)
        out[frames, columns[run]] = _smooth_runs(series[frames, columns[run]], smoothing_px, width)
    return out.reshape(path.shape)
