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


_STEPS = 40  # bisection steps of each run's ridge, log10 in [-12, 12] relative to the largest
_SWEPT = 6  # of them taken by evaluating every run's fit at its midpoint, in one product
_NEWTON = 8  # Newton steps at most, per run, towards the ridge where the fit leaves the tolerance
_PROBE = 1e-12  # from a converged Newton point to the other side of that ridge (log10)


def _smooth_runs(values: np.ndarray, tolerance: float, t_key: tuple[float, ...]) -> np.ndarray:
    """Smooth ``b`` NaN-free runs at the same times at once, ``(n, b, d)``: per run, the smoothest
    trend + RBF fit within ``tolerance``, its ridge found by bisection (``_STEPS`` halvings of
    [-12, 12] in log10 of the ridge over the largest eigenvalue).

    Every run's fit moves away from its values as the ridge grows, so a step's choice (is the fit
    at the midpoint too far?) follows from any ridges known to be within (``below``) or beyond
    (``above``) the tolerance. The first ``_SWEPT`` steps evaluate all runs' midpoints in one
    product; then each run's crossing is located by Newton steps on its largest residual
    (safeguarded by the bracket, the residual's slope taken at its largest point alone) and one
    probe across it; the remaining steps are then decided by ``below``/``above``, and a midpoint
    that falls between them is evaluated. The bisection makes the choices it makes evaluating
    every midpoint, in ~17 products instead of 41."""
    n, b, d = values.shape
    eigenvalues, eigenvectors, trend_projector = _basis(t_key)
    flat = values.reshape(n, b * d)  # the runs side by side: one matrix product serves them all
    trend = _times(trend_projector, flat)
    coeffs = _times(eigenvectors.T, flat - trend).reshape(n, b, d)  # in the kernel's eigenbasis
    scale = eigenvalues.max()

    def shrink(log_lam: np.ndarray) -> np.ndarray:
        lam = 10.0**log_lam * scale  # one ridge per run
        return eigenvalues[:, None] / (eigenvalues[:, None] + lam[None, :])  # (n, runs)

    def fit(log_lam: np.ndarray) -> np.ndarray:
        shrunk = shrink(log_lam)[:, :, None] * coeffs
        return trend + _times(eigenvectors, shrunk.reshape(n, b * d))

    def excess(
        log_lam: np.ndarray, runs: np.ndarray, where: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Per run of ``runs`` at its ``log_lam``: the largest residual less ``tolerance`` (> 0:
        too far: the bisection's test); with ``where``, also that residual's place, signed
        (flat index in the run's (n, d) block, ``-1 - index`` where the residual is negative)."""
        k = len(runs)
        if k == b:  # every run, in order
            base, values_of, part = trend, flat, shrink(log_lam)[:, :, None] * coeffs
        else:
            cols = (runs[:, None] * d + np.arange(d)).reshape(-1)
            base, values_of = trend[:, cols], flat[:, cols]
            part = shrink(log_lam)[:, :, None] * coeffs[:, runs]
        off = base + _times(eigenvectors, part.reshape(n, k * d)) - values_of
        far = np.abs(off)
        column = far.max(axis=0).reshape(k, d)
        largest = column.max(axis=1) - tolerance
        if not where:
            return largest, None
        dim = column.argmax(axis=1)
        point = far.argmax(axis=0).reshape(k, d)[np.arange(k), dim]
        at = point * d + dim
        signed = off[point, np.arange(k) * d + dim]
        return largest, np.where(signed < 0, -1 - at, at)

    every = np.arange(b)
    lo, hi = np.full(b, -12.0), np.full(b, 12.0)
    g_above = excess(hi, every)[0]
    smoothest = g_above <= 0  # these runs take the strongest ridge tried
    below = np.where(smoothest, np.inf, -np.inf)  # a ridge known within the tolerance (or none)
    above, g_below = hi.copy(), np.full(b, np.nan)  # and one known beyond it
    for _ in range(_SWEPT):
        mid = 0.5 * (lo + hi)
        g = excess(mid, every)[0]
        bad = g > 0
        hi, lo = np.where(bad, mid, hi), np.where(bad, lo, mid)
        above, g_above = np.where(bad, mid, above), np.where(bad, g, g_above)
        below = np.where(bad | smoothest, below, mid)
        g_below = np.where(bad, g_below, g)
    low = np.flatnonzero(~smoothest & ~np.isfinite(below))  # too far at every midpoint so far
    if len(low):  # the weakest ridge: within (Newton's lower end) or beyond (every step too far)
        g = excess(lo[low], low)[0]
        beyond = g > 0
        above[low] = np.where(beyond, lo[low], above[low])
        below[low] = np.where(beyond, -np.inf, lo[low])
        g_below[low] = g
    runs = np.flatnonzero(~smoothest & np.isfinite(below))
    with np.errstate(divide="ignore", invalid="ignore"):  # first guess: the secant (or NaN)
        x = (below * g_above - above * g_below)[runs] / (g_above - g_below)[runs]
    for _ in range(_NEWTON):
        if not len(runs):
            break
        x = np.where((x > below[runs]) & (x < above[runs]), x, 0.5 * (below[runs] + above[runs]))
        g, at = excess(x, runs, where=True)
        bad = g > 0
        above[runs] = np.where(bad, x, above[runs])
        below[runs] = np.where(bad, below[runs], x)
        slope = _slope(eigenvectors, coeffs, shrink(x), runs, at)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(slope > 0, g / slope, np.nan)
        done = np.abs(step) < _PROBE / 8
        # converged: one probe across the crossing, onto the side not yet known
        if done.any():
            side = np.where(bad[done], -_PROBE, _PROBE)
            probe, of = x[done] + side, runs[done]
            inside = (probe > below[of]) & (probe < above[of])
            probe, of = probe[inside], of[inside]
            if len(of):
                too_far = excess(probe, of)[0] > 0
                above[of] = np.where(too_far, probe, above[of])
                below[of] = np.where(too_far, below[of], probe)
        keep = ~done & (above[runs] - below[runs] > _PROBE)
        runs, x = runs[keep], (x - step)[keep]
    for _ in range(_STEPS - _SWEPT):
        mid = 0.5 * (lo + hi)
        bad = mid >= above
        unsure = np.flatnonzero((mid > below) & (mid < above))
        if len(unsure):
            too_far = excess(mid[unsure], unsure)[0] > 0
            bad[unsure] = too_far
            above[unsure] = np.where(too_far, mid[unsure], above[unsure])
            below[unsure] = np.where(too_far, below[unsure], mid[unsure])
        hi, lo = np.where(bad, mid, hi), np.where(bad, lo, mid)
    return fit(np.where(smoothest, 12.0, lo)).reshape(n, b, d)


def _slope(
    eigenvectors: np.ndarray, coeffs: np.ndarray, shrink: np.ndarray, runs: np.ndarray,
    signed_at: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """d/d(log10 ridge) of the magnitude of each run's residual at ``signed_at`` (``excess``'s
    index: flat in the run's (n, d) block, ``-1 - index`` where the residual is negative). The
    fit there is trend + Σ_k V[i, k] s_k c_k with s_k = e_k / (e_k + λ), so its slope is
    Σ_k V[i, k] c_k ds_k/dlog10 λ, ds_k/dlog10 λ = -ln 10 s_k (1 - s_k)."""
    d = coeffs.shape[2]
    at = np.where(signed_at < 0, -1 - signed_at, signed_at)
    point, dim = at // d, at % d
    c = coeffs[:, runs, dim]  # (n, k): each run's coefficients of that coordinate
    ds = -np.log(10.0) * shrink * (1.0 - shrink)
    slope = np.einsum("kn,nk->k", eigenvectors[point], ds * c)
    return np.where(signed_at < 0, -slope, slope)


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
    keys: dict[tuple[int, int], tuple[float, ...]] = {}  # runs at the same frames, one key
    for k in np.flatnonzero(lengths >= _MIN_RUN):
        start, length = int(starts[k]), int(lengths[k])
        key = keys.get((start, length))
        if key is None:
            at = t[start : start + length]
            key = keys[start, length] = tuple(np.round(at - at[0], 9).tolist())
        groups.setdefault(key, []).append(int(k))
    for t_key, members in groups.items():
        run = np.asarray(members)
        frames = starts[run][None, :] + np.arange(len(t_key))[:, None]  # (n, b)
        out[frames, columns[run]] = _smooth_runs(series[frames, columns[run]], smoothing_px, t_key)
    return out.reshape(path.shape)
