"""The study's compiled kernels: the linear triangulation of many stereo point pairs, and the
metrics of many (plan, human) path pairs.

``vision.stereo.triangulate`` solves each pair's DLT system with one LAPACK SVD of a 4 × 4
matrix; a study row triangulates ~10⁴ pairs, where numpy's per-matrix call costs more than the
arithmetic. ``dlt_points`` solves the same row-normalised system per pair by one-sided Jacobi
rotations (Hestenes) and takes the right singular vector of the smallest singular value: the
same point up to rounding (tests/evaluation/test_kernels.py holds it to ``triangulate``).

``pair_metrics`` is ``metrics.path_metrics_many`` for a study row's ~450 pairs per basis: each
path resampled as ``resample.resample_many`` does it (parameter, advancing knots, the
not-a-knot spline's tridiagonal system solved as LAPACK's ``dgtsv`` solves it, evaluation) and
APD, MSD and R² summed as numpy sums (pairwise along a contiguous axis, in order across points),
operation for operation, so the cells are the same bits (tests/evaluation/test_kernels.py).
It is ``resample_each`` of the human paths, then ``pair_metrics_given`` (each plan resampled to
its human's points, then measured), which the study calls itself with each human resampled once
per point count and kept (``cells.study_metrics``).

The kernels are numba's (``tpi_logs.compiled``); ``python_twin()`` runs them as plain Python.
"""

from __future__ import annotations

import math
import types
from functools import cache

import numpy as np

from tpi_logs.compiled import compiled, on_warm_up, twins

AT_INFINITY = 1e-12
"""Homogeneous coordinate of a unit DLT solution below which the point is at infinity (the
value of ``vision.stereo.AT_INFINITY``)."""
_SWEEPS = 60  # Jacobi sweeps at most; a 4 × 4 system converges in ~6
_ORTHOGONAL = 1e-15  # columns whose cosine is below this are taken as orthogonal


@compiled(defer=True)
def dlt_points(left, right, projections, max_depth):  # pragma: no cover - compiled
    """3-D points (n, 3) of the pairs ``left``/``right`` (n, 2) px seen through ``projections``
    (2, 3, 4): NaN where a pair is not finite, its point at infinity, behind the cameras or at
    a depth of ``max_depth`` or more (``vision.stereo.depth_limit``; ``inf``: no bound)."""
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
        if 0 < z < max_depth:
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


@compiled(defer=True)
def pairwise_sum(values, start, n):  # pragma: no cover - compiled
    """``values[start:start + n].sum()`` as numpy adds a contiguous run: ``block_sum`` for up
    to 128 values, else the sum of two halves split at a multiple of 8, recursively (written
    with a stack: numba's cache does not load recursive functions)."""
    if n <= 128:
        return block_sum(values, np.int64(start), n)  # not a literal 0: one specialisation
    depth = 64
    starts, sizes = np.empty(depth, np.int64), np.empty(depth, np.int64)
    stage, left, right = np.zeros(depth, np.int64), np.empty(depth), np.empty(depth)
    top = 0
    starts[0], sizes[0] = start, n
    while True:
        size = sizes[top]
        half = size // 2 - (size // 2) % 8
        if size <= 128 or stage[top] == 2:
            value = block_sum(values, starts[top], size) if size <= 128 else left[top] + right[top]
            top -= 1
            if top < 0:
                return value
            if stage[top] == 1:
                left[top] = value
            else:
                right[top] = value
        elif stage[top] == 0:
            stage[top] = 1
            top += 1
            starts[top], sizes[top], stage[top] = starts[top - 1], half, 0
        else:
            stage[top] = 2
            top += 1
            starts[top], sizes[top], stage[top] = starts[top - 1] + half, size - half, 0


@compiled(defer=True)
def block_sum(values, start, n):  # pragma: no cover - compiled
    """numpy's sum of up to 128 contiguous values: in order below 8, else eight running sums
    joined pairwise, then the rest in order."""
    if n < 8:
        total = -0.0
        for i in range(n):
            total += values[start + i]
        return total
    r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
    r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
    i = 8
    while i < n - n % 8:
        r0 += values[start + i]
        r1 += values[start + i + 1]
        r2 += values[start + i + 2]
        r3 += values[start + i + 3]
        r4 += values[start + i + 4]
        r5 += values[start + i + 5]
        r6 += values[start + i + 6]
        r7 += values[start + i + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        total += values[start + i]
        i += 1
    return total


@compiled(defer=True)
def resampled(paths, start, p, n, arc, out):  # pragma: no cover - compiled
    """``out`` (n, D) ← the path ``paths[start:start + p]`` on n points as
    ``resample.resample_many`` makes it; False when its spline is one of scipy's special cases
    (2 or 3 advancing points), which ``out`` then does not hold."""
    dim = paths.shape[1]
    if not arc and p == n:
        for i in range(n):
            for c in range(dim):
                out[i, c] = paths[start + i, c]
        return True
    u = np.empty(p)
    ramp = 1.0 / max(p - 1, 1)
    for i in range(p):
        u[i] = i * ramp
    u[p - 1] = 1.0 if p > 1 else 0.0
    if arc:
        length = np.empty(p)
        length[0] = 0.0
        for i in range(1, p):
            step = -0.0
            for c in range(dim):
                gap = paths[start + i, c] - paths[start + i - 1, c]
                step += gap * gap
            length[i] = length[i - 1] + math.sqrt(step)
        total = length[p - 1]
        if total > 0:
            for i in range(p):
                u[i] = length[i] / total
    keep = np.empty(p, np.int64)
    k = 1
    keep[0] = 0
    for i in range(1, p):
        if u[i] - u[i - 1] > 0:
            keep[k] = i
            k += 1
    if k < 2:
        for j in range(n):
            for c in range(dim):
                out[j, c] = paths[start, c]
        return True
    if k < 4:
        return False
    x = np.empty(k)
    y = np.empty((k, dim))
    for i in range(k):
        x[i] = u[keep[i]]
        for c in range(dim):
            y[i, c] = paths[start + keep[i], c]
    spline_at(x, y, n, out)
    return True


@compiled(defer=True)
def spline_at(x, y, n, out):  # pragma: no cover - compiled
    """``out`` (n, D): the not-a-knot cubic spline through knots ``x`` (k >= 4,), ``y`` (k, D) at
    n points uniform in [0, 1], by ``resample._splines_at``'s formulas."""
    k, dim = y.shape
    last = k - 1
    dx = np.empty(last)
    slope = np.empty((last, dim))
    for i in range(last):
        dx[i] = x[i + 1] - x[i]
        for c in range(dim):
            slope[i, c] = (y[i + 1, c] - y[i, c]) / dx[i]
    lower, diagonal, upper = np.zeros(last), np.empty(k), np.zeros(last)
    s = np.empty((k, dim))
    for i in range(1, last):
        diagonal[i] = 2 * (dx[i - 1] + dx[i])
        upper[i] = dx[i - 1]
        for c in range(dim):
            s[i, c] = 3 * (dx[i] * slope[i - 1, c] + dx[i - 1] * slope[i, c])
    for i in range(last - 1):
        lower[i] = dx[i + 1]
    d0 = x[2] - x[0]
    diagonal[0] = dx[1]
    upper[0] = d0
    for c in range(dim):
        s[0, c] = ((dx[0] + 2 * d0) * dx[1] * slope[0, c] + dx[0] * dx[0] * slope[1, c]) / d0
    d1 = x[last] - x[last - 2]
    diagonal[last] = dx[last - 2]
    lower[last - 1] = d1
    for c in range(dim):
        s[last, c] = (
            dx[last - 1] * dx[last - 1] * slope[last - 2, c]
            + (2 * d1 + dx[last - 1]) * dx[last - 2] * slope[last - 1, c]
        ) / d1
    tridiagonal_solve(lower, diagonal, upper, s)
    step = 1.0 / (n - 1)
    i = 0
    for j in range(n):
        at = j * step if j < n - 1 else 1.0
        while i < last - 1 and x[i + 1] <= at:
            i += 1
        h = at - x[i]
        hh = h * h
        for c in range(dim):
            t = (s[i, c] + s[i + 1, c] - 2 * slope[i, c]) / dx[i]
            c0 = t / dx[i]
            c1 = (slope[i, c] - s[i, c]) / dx[i] - t
            out[j, c] = y[i, c] + s[i, c] * h + c1 * hh + c0 * (hh * h)


@compiled(defer=True)
def tridiagonal_solve(lower, diagonal, upper, b):  # pragma: no cover - compiled
    """Solve the tridiagonal system in place (``b`` (k, D) becomes the solution) as LAPACK's
    ``dgtsv`` does (Gaussian elimination with partial pivoting), which ``solve_banded`` calls."""
    k, dim = b.shape
    for i in range(k - 1):
        if abs(diagonal[i]) >= abs(lower[i]):
            fact = lower[i] / diagonal[i]
            diagonal[i + 1] = diagonal[i + 1] - fact * upper[i]
            for c in range(dim):
                b[i + 1, c] = b[i + 1, c] - fact * b[i, c]
            lower[i] = 0.0
        else:
            fact = diagonal[i] / lower[i]
            diagonal[i] = lower[i]
            temp = diagonal[i + 1]
            diagonal[i + 1] = upper[i] - fact * temp
            if i < k - 2:
                lower[i] = upper[i + 1]
                upper[i + 1] = -fact * lower[i]
            else:
                lower[i] = 0.0
            upper[i] = temp
            for c in range(dim):
                temp = b[i, c]
                b[i, c] = b[i + 1, c]
                b[i + 1, c] = temp - fact * b[i + 1, c]
    for c in range(dim):
        b[k - 1, c] = b[k - 1, c] / diagonal[k - 1]
        b[k - 2, c] = (b[k - 2, c] - upper[k - 2] * b[k - 1, c]) / diagonal[k - 2]
        for i in range(k - 3, -1, -1):
            b[i, c] = (b[i, c] - upper[i] * b[i + 1, c] - lower[i] * b[i + 2, c]) / diagonal[i]


@compiled(defer=True)
def pair_metrics(plans, plan_at, humans, human_at, arc):  # pragma: no cover - compiled
    """APD, MSD and R² (3, B) of the B pairs (plan b = ``plans[plan_at[b]:plan_at[b + 1]]``,
    human b likewise), both on n = max(p, q) points (time or ``arc`` basis), as
    ``metrics.path_metrics_many``; and (B,) False where that needs scipy (``resampled``):
    the humans resampled (``resample_each``), then ``pair_metrics_given``."""
    pairs = len(plan_at) - 1
    ns = np.empty(pairs, np.int64)
    for b in range(pairs):
        ns[b] = max(plan_at[b + 1] - plan_at[b], human_at[b + 1] - human_at[b])
    given, fine = resample_each(humans, human_at, ns, arc)
    given_at = np.zeros(pairs + 1, np.int64)
    for b in range(pairs):
        given_at[b + 1] = given_at[b] + ns[b]
    out, done = pair_metrics_given(plans, plan_at, given, given_at, arc)
    for b in range(pairs):
        if not fine[b]:
            done[b] = False
            for m in range(3):
                out[m, b] = np.nan
    return out, done


@compiled(defer=True)
def resample_each(paths, at, ns, arc):  # pragma: no cover - compiled
    """Path b = ``paths[at[b]:at[b + 1]]`` on ``ns[b]`` points (``resampled``), concatenated
    (Σ ns, D), and (B,) False where that needs scipy (those rows are not set)."""
    count = len(at) - 1
    starts = np.zeros(count + 1, np.int64)
    for b in range(count):
        starts[b + 1] = starts[b] + ns[b]
    out = np.empty((starts[count], paths.shape[1]))
    done = np.ones(count, np.bool_)
    for b in range(count):
        done[b] = resampled(
            paths, at[b], at[b + 1] - at[b], ns[b], arc, out[starts[b] : starts[b + 1]]
        )
    return out, done


@compiled(defer=True)
def pair_metrics_given(plans, plan_at, humans, human_at, arc):  # pragma: no cover - compiled
    """``pair_metrics`` of B pairs whose human paths are given resampled already (human b =
    ``humans[human_at[b]:human_at[b + 1]]``, on its n = max(p, q) points, ``resample_each``):
    each plan is resampled to its human's n points."""
    pairs = len(plan_at) - 1
    dim = plans.shape[1]
    out = np.full((3, pairs), np.nan)
    done = np.ones(pairs, np.bool_)
    values = np.empty(3)
    for b in range(pairs):
        p, n = plan_at[b + 1] - plan_at[b], human_at[b + 1] - human_at[b]
        a = np.empty((n, dim))
        if not resampled(plans, plan_at[b], p, n, arc, a):
            done[b] = False
            continue
        equal_length(a, humans[human_at[b] : human_at[b + 1]], values)
        for m in range(3):
            out[m, b] = values[m]
    return out, done


@compiled(defer=True)
def equal_length(a, b, out):  # pragma: no cover - compiled
    """``out`` (3,) ← APD, MSD, R² of (n, D) paths, as ``metrics.equal_length_metrics`` sums."""
    n, dim = a.shape
    steps = np.empty(max(n - 1, 1))
    lengths = np.empty(2)
    for side in range(2):
        for i in range(n - 1):
            total = -0.0
            for c in range(dim):
                gap = a[i + 1, c] - a[i, c] if side == 0 else b[i + 1, c] - b[i, c]
                total += gap * gap
            steps[i] = math.sqrt(total)
        lengths[side] = pairwise_sum(steps, 0, n - 1)
    out[0] = abs(lengths[0] - lengths[1])
    squares = np.empty(n)
    for i in range(n):
        total = -0.0
        for c in range(dim):
            gap = a[i, c] - b[i, c]
            total += gap * gap
        squares[i] = total
    out[1] = pairwise_sum(squares, 0, n) / n
    mean_a, mean_b = np.empty(dim), np.empty(dim)
    for c in range(dim):
        sa, sb = a[0, c], b[0, c]
        for i in range(1, n):
            sa += a[i, c]
            sb += b[i, c]
        mean_a[c], mean_b[c] = sa / n, sb / n
    cross, square_a, square_b = np.empty(n * dim), np.empty(n * dim), np.empty(n * dim)
    for i in range(n):
        for c in range(dim):
            ca, cb = a[i, c] - mean_a[c], b[i, c] - mean_b[c]
            cross[i * dim + c] = ca * cb
            square_a[i * dim + c] = ca * ca
            square_b[i * dim + c] = cb * cb
    num = pairwise_sum(cross, 0, n * dim)
    den = math.sqrt(pairwise_sum(square_a, 0, n * dim) * pairwise_sum(square_b, 0, n * dim))
    out[2] = num / den if den > 0 else np.nan


def triangulate_points(
    left: np.ndarray, right: np.ndarray, projections: np.ndarray, max_depth: float = math.inf
) -> np.ndarray:
    """``dlt_points`` of (..., 2) pixel arrays through the (2, 3, 4) left/right projections:
    points (..., 3) in the projections' unit (``vision.stereo.triangulate``'s points; its
    ``min_disparity`` is ``max_depth = vision.stereo.depth_limit(stereo, min_disparity)``)."""
    left = np.asarray(left, dtype=np.float64)
    right = np.asarray(right, dtype=np.float64)
    if left.shape != right.shape or left.shape[-1:] != (2,):
        raise ValueError(f"left {left.shape} and right {right.shape} must both be (..., 2)")
    flat = dlt_points(
        np.ascontiguousarray(left.reshape(-1, 2)),
        np.ascontiguousarray(right.reshape(-1, 2)),
        np.ascontiguousarray(projections, dtype=np.float64),
        float(max_depth),
    )
    return flat.reshape(*left.shape[:-1], 3)


@cache
def python_twin() -> types.SimpleNamespace:
    """This module's kernels as plain Python functions calling each other (slow)."""
    return twins(globals())


def _warm_up() -> None:
    """Compile (or load from numba's cache) the kernels on one point pair."""
    projections = np.zeros((2, 3, 4))
    projections[:, 0, 0] = projections[:, 1, 1] = projections[:, 2, 2] = 1.0
    projections[1, 0, 3] = -0.1
    dlt_points(np.zeros((1, 2)), np.full((1, 2), -0.1), projections, math.inf)
    path = np.column_stack([np.linspace(0.0, 1.0, 5), np.linspace(0.0, 2.0, 5) ** 2])
    at = np.array([0, 5], np.int64)
    pair_metrics(path, at, path[::-1].copy(), at, True)
    ns = np.array([7], np.int64)
    resampled_path, _ = resample_each(path, at, ns, True)
    pair_metrics_given(path, at, resampled_path, np.array([0, 7], np.int64), True)


on_warm_up(_warm_up)
