"""Path metrics of the paper (V-D): APD (12), MSD (13), R² (14), and the cubic-spline resampling
that brings two paths to the same number of points (the shorter is lengthened).

Paths are (p, d) or (p, m, d) arrays of the same units (px or metres). Resampling ``by="time"``
spaces the new points uniformly in step index (the paper's choice: both paths run start to end
in their own time); ``by="arclength"`` spaces them uniformly along the path's length, which
compares shapes regardless of speed. R² is the vector correlation exactly as printed in (14),
not squared: 1 for paths that agree up to a translation, -1 for a reversed line, NaN when a path
does not move.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.linalg import solve_banded

from tpi_logs.errors import TpiError

BY = ("time", "arclength")


@dataclass(frozen=True)
class PathMetrics:
    """APD (path units), MSD (squared path units) and R² of one plan against a human path.

    Fields are floats for one pair and arrays (B,) for ``equal_length_metrics`` on a batch.
    """

    apd: float | np.ndarray
    msd: float | np.ndarray
    r2: float | np.ndarray


def _parameter(path: np.ndarray, by: str) -> np.ndarray:
    """Spline parameter in [0, 1] of each point: step index or cumulative length."""
    p = len(path)
    if by == "time":
        return np.linspace(0.0, 1.0, p)
    steps = np.linalg.norm(np.diff(path.reshape(p, -1), axis=0), axis=1)
    length = np.concatenate([[0.0], np.cumsum(steps)])
    return length / length[-1] if length[-1] > 0 else np.linspace(0.0, 1.0, p)


def resample(path: np.ndarray, n: int, *, by: str = "time") -> np.ndarray:
    """Resample a path (p, ...) to n points on a cubic spline through it (see module docs)."""
    pts = np.asarray(path, dtype=float)
    _check_basis("resample", by)
    _check_resample(pts, n)
    u = _parameter(pts, by)
    keep = np.concatenate([[True], np.diff(u) > 0])  # drop points that do not advance
    if keep.sum() < 2:
        return np.repeat(pts[:1], n, axis=0)
    spline = CubicSpline(u[keep], pts[keep], axis=0)
    return spline(np.linspace(0.0, 1.0, n))


def _check_basis(name: str, by: str) -> None:
    """``by`` is a resampling basis of ``BY``."""
    if by not in BY:
        raise TpiError(f"{name}: by must be one of {BY}, got {by!r}")


def _check_resample(pts: np.ndarray, n: int) -> None:
    """A path to resample has >= 2 finite points and goes to n >= 2 points."""
    if pts.ndim < 2 or len(pts) < 2 or n < 2:
        raise TpiError(f"resample: need a path of >= 2 points and n >= 2, got {pts.shape}, {n}")
    if not np.isfinite(pts).all():
        raise TpiError("resample: path contains NaN or inf")


def _check_comparable(a: np.ndarray, b: np.ndarray) -> None:
    """Plan and human path are both (p, d) or (p, m, d) with the same trailing shape."""
    if a.shape[1:] != b.shape[1:] or a.ndim not in (2, 3):
        raise TpiError(f"path_metrics: paths {a.shape} and {b.shape} are not comparable")


def equal_length_metrics(plan: np.ndarray, human: np.ndarray) -> PathMetrics:
    """APD, MSD and R² of equally long paths (..., N, d), vectorised over the leading axes."""
    a = np.asarray(plan, dtype=float)
    b = np.asarray(human, dtype=float)
    if a.shape != b.shape:
        raise TpiError(f"metrics: paths must have the same shape, got {a.shape} and {b.shape}")
    la = np.linalg.norm(np.diff(a, axis=-2), axis=-1).sum(-1)
    lb = np.linalg.norm(np.diff(b, axis=-2), axis=-1).sum(-1)
    apd = np.abs(la - lb)
    msd = ((a - b) ** 2).sum(-1).mean(-1)
    ca = a - a.mean(-2, keepdims=True)
    cb = b - b.mean(-2, keepdims=True)
    num = (ca * cb).sum((-1, -2))
    den = np.sqrt((ca**2).sum((-1, -2)) * (cb**2).sum((-1, -2)))
    r2 = np.divide(num, den, out=np.full(np.shape(num), np.nan), where=den > 0)
    if np.ndim(apd) == 0:
        return PathMetrics(float(apd), float(msd), float(r2))
    return PathMetrics(apd, msd, r2)


def path_metrics(plan_path: np.ndarray, human_path: np.ndarray, *, by: str = "time") -> PathMetrics:
    """Metrics of a planned path against the human one (both (p, d) or (p, m, d)).

    ``by="time"`` lengthens the shorter path to the longer one's number of points (the paper);
    ``by="arclength"`` resamples both to that number of points, uniformly in length. With
    several markers (p, m, d) each point is the stacked (m·d) vector of all markers.
    """
    _check_basis("path_metrics", by)
    a = np.asarray(plan_path, dtype=float)
    b = np.asarray(human_path, dtype=float)
    _check_comparable(a, b)
    n = max(len(a), len(b))
    if by == "arclength" or len(a) != n:
        a = resample(a, n, by=by)
    if by == "arclength" or len(b) != n:
        b = resample(b, n, by=by)
    return equal_length_metrics(a.reshape(n, -1), b.reshape(n, -1))


def compare(planned: np.ndarray, human: np.ndarray, *, basis: str = "time") -> PathMetrics:
    """``path_metrics`` named as the evaluation calls it: ``basis`` "time" or "arc"."""
    return path_metrics(planned, human, by="arclength" if basis in ("arc", "arclength") else basis)


def resample_many(
    paths: Sequence[np.ndarray], sizes: Sequence[int], *, by: str = "time"
) -> list[np.ndarray]:
    """``resample`` of many paths at once, path b to ``sizes[b]`` points; equal to the loop.

    The splines' tridiagonal systems are stacked into one block-diagonal system and solved by
    the same LAPACK call ``CubicSpline`` makes, so the evaluation's thousands of short paths do
    not each pay scipy's per-call set-up. Paths must share their trailing shape.
    """
    _check_basis("resample", by)
    pts = [np.asarray(p, dtype=float) for p in paths]
    if len(pts) != len(sizes):
        raise TpiError(f"resample: {len(pts)} paths but {len(sizes)} sizes")
    for p, n in zip(pts, sizes, strict=True):
        _check_resample(p, n)
    if not pts:
        return []
    if len({p.shape[1:] for p in pts}) > 1:
        raise TpiError("resample: paths of one batch must share their point shape")
    u, keep, flat = _parameters(pts, by)
    kept = keep.sum(1)
    out: list[np.ndarray | None] = [None] * len(pts)
    batch = []
    for b, (p, n, k) in enumerate(zip(pts, sizes, kept, strict=True)):
        if k < 2:
            out[b] = np.repeat(p[:1], n, axis=0)
        elif k < 4:  # CubicSpline's own special cases (line, parabola)
            out[b] = resample(p, n, by=by)
        else:
            batch.append(b)
    if batch:
        x, y = u[batch][keep[batch]], flat[batch][keep[batch]]
        values = _splines_at(x, y, kept[batch], [int(sizes[b]) for b in batch])
        for b, v in zip(batch, values, strict=True):
            out[b] = v.reshape(int(sizes[b]), *pts[b].shape[1:])
    return out  # type: ignore[return-value]


def _parameters(pts: list[np.ndarray], by: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_parameter`` and the advancing-point mask of many paths, padded to (B, P)."""
    lengths = np.array([len(p) for p in pts])
    big = int(lengths.max())
    valid = np.arange(big) < lengths[:, None]
    flat = np.zeros((len(pts), big, pts[0][0].size))
    flat[valid] = np.concatenate([p.reshape(len(p), -1) for p in pts])
    steps = np.linalg.norm(np.diff(flat, axis=1), axis=-1) * valid[:, 1:]
    rows = np.arange(len(pts))
    ramp = np.arange(big) * (1.0 / (lengths - 1))[:, None]  # np.linspace(0, 1, p), bit for bit
    ramp[rows, lengths - 1] = 1.0
    if by == "time":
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


def path_metrics_many(
    plans: Sequence[np.ndarray], humans: Sequence[np.ndarray], *, by: str = "time"
) -> PathMetrics:
    """``path_metrics`` of many (plan, human) pairs at once, arrays (B,); equal to the loop."""
    _check_basis("path_metrics", by)
    a = [np.asarray(p, dtype=float) for p in plans]
    b = [np.asarray(h, dtype=float) for h in humans]
    if len(a) != len(b):
        raise TpiError(f"path_metrics: {len(a)} plans but {len(b)} human paths")
    for p, h in zip(a, b, strict=True):
        _check_comparable(p, h)
    sizes = [max(len(p), len(h)) for p, h in zip(a, b, strict=True)]
    both = a + b
    todo = [i for i, p in enumerate(both) if by == "arclength" or len(p) != sizes[i % len(a)]]
    keys = [(id(both[i]), sizes[i % len(a)]) for i in todo]
    unique = dict(zip(keys, todo, strict=True))  # a path shared by several pairs: resampled once
    made = resample_many([both[i] for i in unique.values()], [n for _, n in unique], by=by)
    resampled = dict(zip(unique, made, strict=True))
    for i, key in zip(todo, keys, strict=True):
        both[i] = resampled[key]
    values = np.full((3, len(a)), np.nan)
    for n in set(sizes):
        group = [i for i, m in enumerate(sizes) if m == n]
        same = equal_length_metrics(
            np.stack([both[i].reshape(n, -1) for i in group]),
            np.stack([both[len(a) + i].reshape(n, -1) for i in group]),
        )
        values[:, group] = same.apd, same.msd, same.r2
    return PathMetrics(*values)
