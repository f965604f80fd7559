"""The paper's Gaussian RBF smoothing of an extracted path, with its 0.5 px parameter (V-C).

Our reading: the paper takes 0.5 px as the least uncertainty of a marker position (pixel
quantisation: the truth lies within +-0.5 px of the reading) and smooths "with smoothing
parameter 0.5 px", i.e. the smoothed path may move away from each reading by that uncertainty
and no more. So each coordinate of each marker is fitted over time by a Gaussian radial basis
function regression (a Gaussian kernel over time, one centre per frame, on top of a
straight-line trend) whose ridge regularisation is chosen, by bisection, as the strongest that
keeps every residual within 0.5 px. Runs of frames separated by NaN (unfilled gaps) are smoothed
separately; NaN stays NaN.

Time is the frames' stamps when they are given (a recorded motion: a dropped frame leaves a
longer step, not a shifted path, and the kernel is as wide in seconds at any frame rate), else
the frame index (a plan's steps).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

SMOOTHING_PX = 0.5
"""The paper's smoothing parameter: the half-width of the position uncertainty, in pixels."""

KERNEL_FRAMES = 3.0
"""Width (standard deviation) of the Gaussian basis functions over frame indices, in frames."""

KERNEL_S = 0.15
"""Width (standard deviation) of the Gaussian basis functions over stamps, in seconds."""

_MIN_RUN = 4  # shorter runs are left as read: too few frames to tell noise from motion
_SERIAL_PRODUCT = 2**18  # OpenBLAS runs a product of m n k below this on one thread


@lru_cache(maxsize=32)
def _basis(t_key: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigen-decomposition of the ``n x n`` Gaussian kernel matrix at times ``t_key`` (in kernel
    widths from the first) and the trend projector."""
    t = np.asarray(t_key, dtype=np.float64)
    n = len(t)
    gram = np.exp(-0.5 * (t[:, None] - t[None, :]) ** 2)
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


def _smooth_runs(values: np.ndarray, tolerance: float, t_key: tuple[float, ...]) -> np.ndarray:
    """Smooth ``b`` NaN-free runs at the same times at once, ``(n, b, d)``: per run, the smoothest
    trend + RBF fit within ``tolerance``, its ridge found by a bisection run for all in step."""
    n, b, d = values.shape
    eigenvalues, eigenvectors, trend_projector = _basis(t_key)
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
    path: np.ndarray,
    *,
    smoothing_px: float = SMOOTHING_PX,
    width: float | None = None,
    times: np.ndarray | None = None,
) -> np.ndarray:
    """Smoothed copy of a ``(p, d)`` or ``(p, m, d)`` pixel path (see the module docstring).

    ``times`` (p,) are the frames' stamps in seconds, increasing; ``width`` is the kernel width
    in their unit (default ``KERNEL_S``), or in frames without ``times`` (``KERNEL_FRAMES``).
    Every NaN-free run of every column is smoothed on its own; runs at the same relative times
    share the kernel's eigenbasis and are smoothed together (``_smooth_runs``), which is what
    makes many NaN-padded plans in one call cheap."""
    path = np.asarray(path, dtype=np.float64)
    if times is None:
        t = np.arange(path.shape[0], dtype=np.float64) / (width or KERNEL_FRAMES)
    else:
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        if t.shape != (path.shape[0],):
            raise ValueError(f"times: expected shape ({path.shape[0]},), got {t.shape}")
        if path.shape[0] > 1 and not (np.diff(t) > 0).all():
            raise ValueError("times: must increase")
        t = (t - t[0]) / (width or KERNEL_S) if t.size else t
    series = path.reshape(path.shape[0], -1, path.shape[-1])  # (p, m, d)
    out = series.copy()
    ok = np.isfinite(series).all(axis=2).astype(np.int8)  # (p, m)
    edges = np.diff(np.pad(ok, ((1, 1), (0, 0))), axis=0).T  # (m, p + 1): column by column
    columns, starts = np.nonzero(edges == 1)
    lengths = np.nonzero(edges == -1)[1] - starts  # stops pair with starts in the same order
    groups: dict[tuple[float, ...], list[int]] = {}
    for k in np.flatnonzero(lengths >= _MIN_RUN):
        at = t[starts[k] : starts[k] + lengths[k]]
        groups.setdefault(tuple(np.round(at - at[0], 9).tolist()), []).append(int(k))
    for t_key, members in groups.items():
        run = np.asarray(members)
        frames = starts[run][None, :] + np.arange(len(t_key))[:, None]  # (n, b)
        out[frames, columns[run]] = _smooth_runs(series[frames, columns[run]], smoothing_px, t_key)
    return out.reshape(path.shape)
