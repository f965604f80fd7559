"""The one spline resampler of tpi-logs: a path to n points on a cubic spline through it.

Paths are (p, ...) arrays. ``basis="time"`` spaces the new points uniformly in step index (the
paper's choice, V-D: both paths run start to end in their own time); ``basis="arc"`` spaces them
uniformly along the path's length, which compares shapes regardless of speed. Points that do not
advance the parameter (a repeated point, in the arc basis) are left out of the spline; a path
with fewer than two advancing points is its first point repeated. A path already of n points is
returned as it is in the time basis. Fusion (``imitation.fuse``) and the metrics
(``tpi_logs.metrics``) both resample here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tpi_logs.choices import BASES, Basis, check
from tpi_logs.errors import InvalidArgumentError


def _parameter(path: np.ndarray, basis: Basis) -> np.ndarray:
    """Spline parameter in [0, 1] of each point: step index or cumulative length."""
    p = len(path)
    if basis == "time" or p < 2:
        return np.linspace(0.0, 1.0, p)
    steps = np.linalg.norm(np.diff(path.reshape(p, -1), axis=0), axis=1)
    length = np.concatenate([[0.0], np.cumsum(steps)])
    return length / length[-1] if length[-1] > 0 else np.linspace(0.0, 1.0, p)


def resample(path: np.ndarray, n: int, *, basis: Basis = "time") -> np.ndarray:
    """``path`` (p, ...) resampled to (n, ...) on a cubic spline through it (see module docs).

    Parameters
    ----------
    path : array_like, shape (p, ...)
        Finite points, p >= 1.
    n : int
        Number of points wanted, >= 1.
    basis : {"time", "arc"}
        Uniform in step index or in arc length.
    """
    check("basis", basis, BASES)
    pts = np.asarray(path, dtype=float)
    _check_resample(pts, n)
    if basis == "time" and len(pts) == n:
        return pts.copy()
    u = _parameter(pts, basis)
    keep = np.concatenate([[True], np.diff(u) > 0])  # drop points that do not advance
    if keep.sum() < 2:
        return np.repeat(pts[:1], n, axis=0)
    from scipy.interpolate import CubicSpline  # lazily: scipy.interpolate takes ~0.3 s to import

    spline = CubicSpline(u[keep], pts[keep], axis=0)
    return spline(np.linspace(0.0, 1.0, n))


def _check_resample(pts: np.ndarray, n: int) -> None:
    """A path to resample has >= 1 finite points of >= 1 coordinate and goes to n >= 1 points."""
    if pts.ndim < 2 or len(pts) < 1 or n < 1:
        raise InvalidArgumentError(
            f"path must be (p >= 1, ...) and n >= 1; got shape {pts.shape} and n = {n}"
        )
    if not np.isfinite(pts).all():
        raise InvalidArgumentError("path contains NaN or inf")


def resample_many(
    paths: Sequence[np.ndarray], sizes: Sequence[int], *, basis: Basis = "time"
) -> list[np.ndarray]:
    """``resample`` of many paths at once, path b to ``sizes[b]`` points; equal to the loop.

    The splines' tridiagonal systems are stacked into one block-diagonal system and solved by
    the same LAPACK call ``CubicSpline`` makes, so the evaluation's thousands of short paths do
    not each pay scipy's per-call set-up. Paths must share their trailing shape.
    """
    check("basis", basis, BASES)
    pts = [np.asarray(p, dtype=float) for p in paths]
    if len(pts) != len(sizes):
        raise InvalidArgumentError(f"{len(pts)} paths but {len(sizes)} sizes")
    for p, n in zip(pts, sizes, strict=True):
        _check_resample(p, n)
    if not pts:
        return []
    if len({p.shape[1:] for p in pts}) > 1:
        raise InvalidArgumentError("paths of one batch must share their point shape")
    u, keep, flat = _parameters(pts, basis)
    kept = keep.sum(1)
    out: list[np.ndarray | None] = [None] * len(pts)
    batch = []
    for b, (p, n, k) in enumerate(zip(pts, sizes, kept, strict=True)):
        if basis == "time" and len(p) == n:
            out[b] = p.copy()
        elif k < 2:
            out[b] = np.repeat(p[:1], n, axis=0)
        elif k < 4:  # CubicSpline's own special cases (line, parabola)
            out[b] = resample(p, n, basis=basis)
        else:
            batch.append(b)
    if batch:
        x, y = u[batch][keep[batch]], flat[batch][keep[batch]]
        values = _splines_at(x, y, kept[batch], [int(sizes[b]) for b in batch])
        for b, v in zip(batch, values, strict=True):
            out[b] = v.reshape(int(sizes[b]), *pts[b].shape[1:])
    return out  # type: ignore[return-value]


def _parameters(pts: list[np.ndarray], basis: Basis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_parameter`` and the advancing-point mask of many paths, padded to (B, P)."""
    lengths = np.array([len(p) for p in pts])
    big = int(lengths.max())
    valid = np.arange(big) < lengths[:, None]
    flat = np.zeros((len(pts), big, pts[0][0].size))
    flat[valid] = np.concatenate([p.reshape(len(p), -1) for p in pts])
    steps = np.linalg.norm(np.diff(flat, axis=1), axis=-1) * valid[:, 1:]
    rows = np.arange(len(pts))
    ramp = np.arange(big) * (1.0 / np.maximum(lengths - 1, 1))[:, None]  # np.linspace, bit for bit
    ramp[rows, lengths - 1] = np.where(lengths > 1, 1.0, 0.0)
    if basis == "time":
        u = ramp
    else:
        length = np.concatenate([np.zeros((len(pts), 1)), np.cumsum(steps, axis=1)], axis=1)
        total = length[rows, lengths - 1]
        moving = total > 0
        u = np.where(moving[:, None], length / np.where(moving, total, 1.0)[:, None], ramp)
    keep = np.concatenate([valid[:, :1], np.diff(u, axis=1) > 0], axis=1) & valid
    return u, keep, flat


def _splines_at(
    x: np.ndarray, y: np.ndarray, counts: np.ndarray, sizes: list[int]
) -> list[np.ndarray]:
    """Not-a-knot cubic splines through consecutive runs of ``counts`` knots (x, y (K, D)),
    each evaluated at ``sizes[b]`` points uniform in [0, 1]: scipy ``CubicSpline``'s formulas."""
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    last = first + counts - 1
    dx = np.diff(x)
    inside = np.ones(len(dx), bool)
    inside[last[:-1]] = False  # the gaps between runs
    dx = np.where(inside, dx, 1.0)
    slope = np.diff(y, axis=0) / dx[:, None]
    # the tridiagonal system of the knot slopes, A[0] upper, A[1] diagonal, A[2] lower
    a = np.zeros((3, len(x)))
    a[1, 1:-1] = 2 * (dx[:-1] + dx[1:])
    a[0, 2:] = dx[:-1]
    a[2, :-2] = dx[1:]
    rhs = np.empty_like(y)
    rhs[1:-1] = 3 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
    d0 = x[first + 2] - x[first]
    a[1, first] = dx[first + 1]
    a[0, first + 1] = d0
    rhs[first] = (
        (dx[first, None] + 2 * d0[:, None]) * dx[first + 1, None] * slope[first]
        + dx[first, None] ** 2 * slope[first + 1]
    ) / d0[:, None]
    d1 = x[last] - x[last - 2]
    a[1, last] = dx[last - 2]
    a[2, last - 1] = d1
    rhs[last] = (
        dx[last - 1, None] ** 2 * slope[last - 2]
        + (2 * d1[:, None] + dx[last - 1, None]) * dx[last - 2, None] * slope[last - 1]
    ) / d1[:, None]
    a[0, first[1:]] = 0.0  # no coupling between runs: one solve, the same as one per run
    a[2, last[:-1]] = 0.0
    from scipy.linalg import solve_banded  # lazily: `plan` resamples nothing, and needs no scipy

    s = solve_banded((1, 1), a, rhs, overwrite_ab=True, overwrite_b=True, check_finite=False)
    dxr = dx[:, None]
    t = (s[:-1] + s[1:] - 2 * slope) / dxr
    coeffs = (t / dxr, (slope - s[:-1]) / dxr - t, s[:-1], y[:-1])
    n = np.asarray(sizes)
    at = _ramp(n)
    ends = np.cumsum(n)
    local = np.concatenate(
        [
            np.searchsorted(x[f : f + k], at[e - m : e], side="right")
            for f, k, e, m in zip(first, counts, ends, n, strict=True)
        ]
    )
    i = np.repeat(first, n) + np.clip(local - 1, 0, np.repeat(counts - 2, n))
    h = (at - x[i])[:, None]
    hh = h * h
    values = coeffs[3][i] + coeffs[2][i] * h + coeffs[1][i] * hh + coeffs[0][i] * (hh * h)
    return np.split(values, ends[:-1])


def _ramp(sizes: np.ndarray) -> np.ndarray:
    """``np.linspace(0, 1, n)`` for each n of ``sizes``, concatenated, bit for bit."""
    step = np.repeat(1.0 / (sizes - 1), sizes)
    starts = np.repeat(np.cumsum(sizes) - sizes, sizes)
    ramp = (np.arange(int(sizes.sum())) - starts) * step
    ramp[np.cumsum(sizes) - 1] = 1.0
    return ramp
