"""Minimum-energy route through the candidate clouds (paper, eqs 9-10).

The route takes one candidate per step, its first point fixed at the task start, and minimises
C = Σ_l |m'_l - m'_{l+1}|² (eq 9). Two methods:

* ``"dp"`` (default): the exact dynamic programme (Viterbi over steps), O(p·c²). It works in grid
  units, where every step after the first costs an integer; the first step's cost (from the
  sub-grid start) is rounded to a multiple of 2⁻²⁰ grid², so every sum is exact in float64 and ties
  are broken the same way however the work is arranged: among equal-cost choices the first in
  Fortran order of the offsets. It runs as a compiled kernel (``tpi_logs.compiled``), route by
  route over each step's valid cells: the p steps are sequential, so per-step numpy calls would
  cost far more than the work in them.
* ``"single-pass"``: the paper's rule (10): keep only the best point of the previous step and
  take the candidate nearest to it. It is greedy, O(p·c), and its cost is never below the DP's;
  it is worse when an early cheap step forces expensive later ones.

``taut`` then moves the route's points within their lattice cells to the minimum of the same
energy (the taut string through the cells), which removes the lattice's staircase where the path
moves less than a grid step per sample.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import numpy as np

from tpi_logs.choices import ROUTES, Route, check
from tpi_logs.compiled import ready
from tpi_logs.imitation import kernels
from tpi_logs.imitation.cloud import Cloud, box_offsets
from tpi_logs.imitation.kernels import QUANTUM as _QUANTUM

_FAR = 1e300  # cost of a non-candidate box cell; finite so that 0·_FAR stays 0
_NUMPY_STEPS = 4000  # N·p up to which routes take numpy while the kernels compile


def route(
    cloud: Cloud, start: np.ndarray, *, method: Route = "dp", lengths: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Route N clouds of p steps (``cloud.base`` (N, p, d)) from ``start`` (N, d).

    ``lengths`` (N,) gives each route's real number of steps when clouds are padded to a common
    p; steps past it are ignored. Returns the path (N, p, d) and its cost (N,) (eq 9, squared
    path units), padded steps repeating the last real point.
    """
    check("method", method, ROUTES)
    N, p, d = cloud.base.shape
    # Contiguous, fixed dtypes: one compiled specialisation of each kernel serves every call.
    contiguous = np.ascontiguousarray
    base, valid = contiguous(cloud.base, np.int64), contiguous(cloud.valid, bool)
    start = contiguous(np.asarray(start, dtype=float).reshape(N, d))
    lengths = np.full(N, p, np.int64) if lengths is None else contiguous(lengths, np.int64)
    if p == 1:
        return start[:, None].copy(), np.zeros(N)
    offsets = cloud.offsets
    # Until the kernels are compiled (or loaded from numba's cache) in the background, a few
    # routes take the numpy twins of the kernels (same arithmetic, same results).
    small = N * p <= _NUMPY_STEPS
    fast = ready(wait=not small)
    first = (kernels.first_costs if fast else _first_costs_numpy)(base, start, cloud.grid, offsets)
    if method == "dp":
        order = _fortran(cloud.half, d)
        dp = kernels.dp_kernel if fast else _dp_numpy
        cost, cells = dp(first, base, valid, offsets, order, lengths)
    else:
        steps = np.diff(base, axis=1).astype(float)  # (N, p-1, d), integers
        cost, cells = _single(first, steps, ~valid, offsets, lengths)
    assemble = kernels.assemble if fast else _assemble_numpy
    path = assemble(base, cells, offsets, cloud.grid, start, lengths)
    return path, cost * cloud.grid**2


@cache
def _fortran(half: int, d: int) -> np.ndarray:
    """Fortran position → C index of the box offsets: the order of the DP's tie-breaks."""
    return np.lexsort(box_offsets(half, d).T)


def _first_costs_numpy(base, start, grid, offsets):
    """``kernels.first_costs`` in numpy: the same operations in the same order."""
    total = np.zeros((len(start), len(offsets)))
    for a in range(start.shape[1]):
        gap = (base[:, 1, None, a] + offsets[None, :, a]) - start[:, None, a] / grid
        total += gap * gap
    return np.rint(total / _QUANTUM) * _QUANTUM


def _assemble_numpy(base, cells, offsets, grid, start, lengths):
    """``kernels.assemble`` in numpy."""
    N, p, _ = base.shape
    path = np.empty(base.shape)
    path[:, 0] = start
    path[:, 1:] = grid * (base[:, 1:] + offsets[cells])
    last = np.minimum(lengths, p) - 1
    pad = np.arange(p)[None, :] > last[:, None]
    path[pad] = np.repeat(path[np.arange(N), last], p - 1 - last, axis=0)
    return path


def _dp_numpy(first, base, valid, offsets, order, lengths) -> tuple[np.ndarray, np.ndarray]:
    """``kernels.dp_kernel`` in numpy, for a few routes: one min-plus reduction per step over each
    step's valid cells in Fortran order (padded with cost inf), first minimum on ties."""
    N, p, _ = valid.shape
    keep = valid[:, :, order]  # (N, p, c) in Fortran order
    counts = keep.sum(-1)
    width = int(counts.max())
    rank = np.argsort(~keep, axis=-1, kind="stable")[..., :width]  # valid cells first
    cells = order[rank]  # (N, p, w) C indices of each step's valid cells, padded
    pad = np.where(np.arange(width) < counts[..., None], 0.0, np.inf)  # (N, p, w)
    where = (base[:, :, None, :] + offsets[cells]).astype(float)  # (N, p, w, d) grid units
    rows = np.arange(N)
    ends = np.maximum(np.minimum(lengths, p), 2) - 1
    cost = first[rows[:, None], cells[:, 1]] + pad[:, 1]
    back = np.zeros((N, p, width), np.int64)
    # |a - b|² = |a|² - 2 a·b + |b|² with a, b taken from step - 1's base: small integers and
    # multiples of QUANTUM, so every term and sum is exact (in any order, as a matrix product
    # sums) and equals the difference form bit for bit, without the (N, w', w, d) differences;
    # a path too large for that bound takes the difference form
    half = int(np.abs(offsets).max(initial=0))
    jump = int(np.abs(np.diff(base, axis=1)).max(initial=0)) + half
    bound = float(first.max(initial=0.0)) + (p + 3) * base.shape[-1] * (jump + half) ** 2
    product = bound < 2.0**32
    for step in range(2, int(ends.max()) + 1):
        if product:  # one product: [a, cost + |a|²] · [-2b, 1]; |b|² added to the minimum
            ref = base[:, step - 1, None, :]
            a, b = where[:, step - 1] - ref, where[:, step] - ref  # (N, w', d), (N, w, d)
            left = np.concatenate([a, (cost + _norm2(a))[:, :, None]], axis=2)
            right = np.concatenate([-2.0 * b, np.ones((N, width, 1))], axis=2)
            terms = np.matmul(right, left.swapaxes(1, 2))  # (N, w, w'): w' contiguous
            arg = terms.argmin(2)
            new = (terms.min(2) + _norm2(b)) + pad[:, step]
        else:
            gap = where[:, step, None, :, :] - where[:, step - 1, :, None, :]  # (N, w', w, d)
            terms = cost[:, :, None] + (gap * gap).sum(-1)  # (N, w', w)
            arg = terms.argmin(1)
            new = np.take_along_axis(terms, arg[:, None], 1)[:, 0] + pad[:, step]
        live = (step <= ends)[:, None]
        cost = np.where(live, new, cost)
        back[:, step] = arg
    best = cost.argmin(1)
    total = cost[rows, best]
    chosen = np.empty((N, p - 1), np.int64)
    for n in range(N):
        cur, end = int(best[n]), int(ends[n])
        chosen[n, end - 1 :] = cells[n, end, cur]
        for step in range(end, 1, -1):
            cur = int(back[n, step, cur])
            chosen[n, step - 2] = cells[n, step - 1, cur]
    return total, chosen


def _norm2(x: np.ndarray) -> np.ndarray:
    """Squared norm over the last (short) axis, summed axis by axis: faster than ``sum(-1)``."""
    out = x[..., 0] ** 2
    for a in range(1, x.shape[-1]):
        out += x[..., a] ** 2
    return out


def _single(first, steps, invalid, offsets, lengths) -> tuple[np.ndarray, np.ndarray]:
    """The paper's single pass (10): each step takes the candidate nearest the previous point."""
    N, p, _ = invalid.shape
    rows = np.arange(N)
    cells = np.empty((N, p - 1), np.int64)
    cur = np.maximum(first, invalid[:, 1] * _FAR).argmin(1)
    cost = first[rows, cur]
    cells[:, 0] = cur
    for step in range(2, p):
        gap = steps[:, step - 1, None, :] + offsets[None] - offsets[cur][:, None, :]
        sq = np.maximum(_norm2(gap), invalid[:, step] * _FAR)  # (N, c)
        nxt = sq.argmin(1)
        active = step < lengths
        cost += np.where(active, sq[rows, nxt], 0.0)
        cur = np.where(active, nxt, cur)
        cells[:, step - 1] = cur
    return cost, cells


def taut(
    path: np.ndarray,
    grid: float,
    lengths: np.ndarray | None = None,
    anchors: Sequence[tuple[int, int, np.ndarray]] = (),
    ends: np.ndarray | None = None,
) -> np.ndarray:
    """The route's points moved within their lattice cells to minimise its energy (eq 9).

    ``path`` (N, p, d) are routes from ``route`` (first point the start, the others grid
    points), ``lengths`` (N,) their real numbers of steps. Each point after the first may move
    anywhere in its grid point's cell, the box ±``grid``/2 per axis; the start stays; an anchor
    ``(n, step, position)`` holds that point of route n at the point of its cell nearest
    ``position`` (plan adjustment's targets, which the cell was chosen to meet), and ``ends``
    (N, d) likewise holds each route's last real point (at the goal, say). Energy and
    boxes separate by axis, so each axis is the 1-D problem min Σ (x_{l+1} - x_l)² with
    lo_l <= x_l <= hi_l, x_0 fixed, x_{p-1} free, whose solution is the taut string through the
    boxes (``kernels.taut_axis``). The result (N, p, d) passes through the cells the route
    chose, its energy at most the route's, without the lattice's staircase: where the path moves
    less than a cell per step the route repeats a cell and then jumps, which adds length off the
    lattice's diagonals and bunches the points. Padded steps repeat the last real point.
    """
    path = np.ascontiguousarray(path, dtype=float)
    N, p = path.shape[:2]
    lengths = np.full(N, p, np.int64) if lengths is None else np.asarray(lengths, np.int64)
    lo, hi = path - 0.5 * grid, path + 0.5 * grid
    if ends is not None:
        rows, last = np.arange(N), np.minimum(lengths, p) - 1
        lo[rows, last] = hi[rows, last] = np.clip(ends, lo[rows, last], hi[rows, last])
    for n, step, position in anchors:
        lo[n, step] = hi[n, step] = np.clip(position, lo[n, step], hi[n, step])
    start = np.ascontiguousarray(path[:, 0])
    kernel = kernels.taut_kernel if ready() else kernels.python_twin().taut_kernel
    return kernel(lo, hi, start, np.ascontiguousarray(lengths))
