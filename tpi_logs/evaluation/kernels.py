"""The study's compiled kernels: the linear triangulation of many stereo point pairs.

``vision.stereo.triangulate`` solves each pair's DLT system with one LAPACK SVD of a 4 × 4
matrix; a study row triangulates ~10⁴ pairs, where numpy's per-matrix call costs more than the
arithmetic. ``dlt_points`` solves the same row-normalised system per pair by one-sided Jacobi
rotations (Hestenes) and takes the right singular vector of the smallest singular value: the
same point up to rounding (tests/evaluation/test_kernels.py holds it to ``triangulate``).

The kernels are numba's (``tpi_logs.compiled``); ``python_twin()`` runs them as plain Python.
"""

from __future__ import annotations

import math
import types
from functools import cache

import numpy as np

from tpi_logs.compiled import compiled, on_warm_up

AT_INFINITY = 1e-12
"""Homogeneous coordinate of a unit DLT solution below which the point is at infinity (the
value of ``vision.stereo.AT_INFINITY``)."""
_SWEEPS = 60  # Jacobi sweeps at most; a 4 × 4 system converges in ~6
_ORTHOGONAL = 1e-15  # columns whose cosine is below this are taken as orthogonal


@compiled(defer=True)
def dlt_points(left, right, projections):  # pragma: no cover - compiled
    """3-D points (n, 3) of the pairs ``left``/``right`` (n, 2) px seen through ``projections``
    (2, 3, 4): NaN where a pair is not finite, its point at infinity or behind the cameras."""
    n = left.shape[0]
    out = np.full((n, 3), np.nan)
    a = np.empty((4, 4))
    v = np.empty((4, 4))
    h = np.empty(4)
    for i in range(n):
        if not (
            math.isfinite(left[i, 0])
            and math.isfinite(left[i, 1])
            and math.isfinite(right[i, 0])
            and math.isfinite(right[i, 1])
        ):
            continue
        for c in range(2):
            for r in range(2):
                uv = left[i, r] if c == 0 else right[i, r]
                row = 2 * c + r
                norm = 0.0
                for k in range(4):
                    a[row, k] = uv * projections[c, 2, k] - projections[c, r, k]
                    norm += a[row, k] * a[row, k]
                norm = math.sqrt(norm)
                for k in range(4):
                    a[row, k] /= norm
        null_vector(a, v, h)
        if abs(h[3]) < AT_INFINITY:
            continue
        z = h[2] / h[3]
        if z > 0:
            out[i, 0] = h[0] / h[3]
            out[i, 1] = h[1] / h[3]
            out[i, 2] = z
    return out


@compiled(defer=True)
def null_vector(a, v, h):  # pragma: no cover - compiled
    """``h`` (n,): the unit right singular vector of ``a`` (m, n)'s smallest singular value, by
    one-sided Jacobi rotations of ``a``'s columns (``a`` is overwritten, ``v`` is scratch)."""
    m, n = a.shape
    for p in range(n):
        for q in range(n):
            v[p, q] = 1.0 if p == q else 0.0
    for _ in range(_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for k in range(m):
                    alpha += a[k, p] * a[k, p]
                    beta += a[k, q] * a[k, q]
                    gamma += a[k, p] * a[k, q]
                if gamma == 0.0 or abs(gamma) <= _ORTHOGONAL * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cos = 1.0 / math.sqrt(1.0 + t * t)
                sin = cos * t
                for k in range(m):
                    x, y = a[k, p], a[k, q]
                    a[k, p] = cos * x - sin * y
                    a[k, q] = sin * x + cos * y
                for k in range(n):
                    x, y = v[k, p], v[k, q]
                    v[k, p] = cos * x - sin * y
                    v[k, q] = sin * x + cos * y
        if not rotated:
            break
    smallest, best = np.inf, 0
    for q in range(n):
        total = 0.0
        for k in range(m):
            total += a[k, q] * a[k, q]
        if total < smallest:
            smallest, best = total, q
    for k in range(n):
        h[k] = v[k, best]


def triangulate_points(left: np.ndarray, right: np.ndarray, projections: np.ndarray) -> np.ndarray:
    """``dlt_points`` of (..., 2) pixel arrays through the (2, 3, 4) left/right projections:
    points (..., 3) in the projections' unit (``vision.stereo.triangulate``'s points)."""
    left = np.asarray(left, dtype=np.float64)
    right = np.asarray(right, dtype=np.float64)
    if left.shape != right.shape or left.shape[-1:] != (2,):
        raise ValueError(f"left {left.shape} and right {right.shape} must both be (..., 2)")
    flat = dlt_points(
        np.ascontiguousarray(left.reshape(-1, 2)),
        np.ascontiguousarray(right.reshape(-1, 2)),
        np.ascontiguousarray(projections, dtype=np.float64),
    )
    return flat.reshape(*left.shape[:-1], 3)


@cache
def python_twin() -> types.SimpleNamespace:
    """This module's kernels as plain Python functions calling each other (slow)."""
    space = dict(globals())
    for name, value in list(space.items()):
        py = getattr(value, "py_func", None)
        if py is not None:
            space[name] = types.FunctionType(py.__code__, space, name, py.__defaults__)
    return types.SimpleNamespace(**space)


def _warm_up() -> None:
    """Compile (or load from numba's cache) the kernels on one point pair."""
    projections = np.zeros((2, 3, 4))
    projections[:, 0, 0] = projections[:, 1, 1] = projections[:, 2, 2] = 1.0
    projections[1, 0, 3] = -0.1
    dlt_points(np.zeros((1, 2)), np.full((1, 2), -0.1), projections)


on_warm_up(_warm_up)
