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

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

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
    if by not in BY:
        raise TpiError(f"resample: by must be one of {BY}, got {by!r}")
    if pts.ndim < 2 or len(pts) < 2 or n < 2:
        raise TpiError(f"resample: need a path of >= 2 points and n >= 2, got {pts.shape}, {n}")
    if not np.isfinite(pts).all():
        raise TpiError("resample: path contains NaN or inf")
    u = _parameter(pts, by)
    keep = np.concatenate([[True], np.diff(u) > 0])  # drop points that do not advance
    if keep.sum() < 2:
        return np.repeat(pts[:1], n, axis=0)
    spline = CubicSpline(u[keep], pts[keep], axis=0)
    return spline(np.linspace(0.0, 1.0, n))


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
    if by not in BY:
        raise TpiError(f"path_metrics: by must be one of {BY}, got {by!r}")
    a = np.asarray(plan_path, dtype=float)
    b = np.asarray(human_path, dtype=float)
    if a.shape[1:] != b.shape[1:] or a.ndim not in (2, 3):
        raise TpiError(f"path_metrics: paths {a.shape} and {b.shape} are not comparable")
    n = max(len(a), len(b))
    if by == "arclength" or len(a) != n:
        a = resample(a, n, by=by)
    if by == "arclength" or len(b) != n:
        b = resample(b, n, by=by)
    return equal_length_metrics(a.reshape(n, -1), b.reshape(n, -1))


def compare(planned: np.ndarray, human: np.ndarray, *, basis: str = "time") -> PathMetrics:
    """``path_metrics`` named as the evaluation calls it: ``basis`` "time" or "arc"."""
    return path_metrics(planned, human, by="arclength" if basis in ("arc", "arclength") else basis)
