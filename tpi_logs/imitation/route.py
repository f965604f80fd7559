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
"""

from __future__ import annotations

from functools import cache

import numpy as np

from tpi_logs.choices import ROUTES, Route, check
from tpi_logs.compiled import compiled
from tpi_logs.imitation.cloud import Cloud, box_offsets

_QUANTUM = 2.0**-20  # first-step costs are rounded to this (grid² units) to keep sums exact
_FAR = 1e300  # cost of a non-candidate box cell; finite so that 0·_FAR stays 0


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
    first = _first_costs(base, start, cloud.grid, offsets)  # (N, c), grid² units
    if method == "dp":
        order = _fortran(cloud.half, d)
        cost, cells = dp_kernel(first, base, valid, offsets, order, lengths)
    else:
        steps = np.diff(base, axis=1).astype(float)  # (N, p-1, d), integers
        cost, cells = _single(first, steps, ~valid, offsets, lengths)
    path = _assemble(base, cells, offsets, cloud.grid, start, lengths)
    return path, cost * cloud.grid**2


@cache
def _fortran(half: int, d: int) -> np.ndarray:
    """Fortran position → C index of the box offsets: the order of the DP's tie-breaks."""
    return np.lexsort(box_offsets(half, d).T)


@compiled
def _first_costs(base, start, grid, offsets):  # pragma: no cover - compiled
    """(N, c) squared steps from the sub-grid start to each cell of step 1, in grid² units,
    rounded to ``_QUANTUM`` so that every later sum is exact."""
    N, d = start.shape
    c = offsets.shape[0]
    out = np.empty((N, c))
    for n in range(N):
        for j in range(c):
            total = 0.0
            for a in range(d):
                gap = (base[n, 1, a] + offsets[j, a]) - start[n, a] / grid
                total += gap * gap
            out[n, j] = np.rint(total / _QUANTUM) * _QUANTUM
    return out


@compiled
def _assemble(base, cells, offsets, grid, start, lengths):  # pragma: no cover - compiled
    """The path (N, p, d): the start, then each step's chosen cell (``cells`` (N, p-1)); steps
    past a route's end repeat its last real point."""
    N, p, d = base.shape
    path = np.empty((N, p, d))
    for n in range(N):
        last = min(lengths[n], p) - 1
        path[n, 0] = start[n]
        for step in range(1, last + 1):
            for a in range(d):
                path[n, step, a] = grid * (base[n, step, a] + offsets[cells[n, step - 1], a])
        for step in range(last + 1, p):
            path[n, step] = path[n, last]
    return path


@compiled
def dp_kernel(  # pragma: no cover - compiled
    first: np.ndarray,
    base: np.ndarray,
    valid: np.ndarray,
    offsets: np.ndarray,
    order: np.ndarray,
    lengths: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The ``"dp"`` route kernel (public so benchmarks can read its numba cache stats).

    Exact Viterbi, route by route over each step's valid cells in Fortran order (invalid
    cells never win, so dropping them keeps the passes' tie-breaks: among equal costs the first
    in Fortran order wins). Cell positions are integers (grid units), so every sum is exact.
    Returns the cost (N,) in grid² and the chosen cell (N, p-1) per step."""
    N, p, c = valid.shape
    d = offsets.shape[1]
    total = np.empty(N)
    chosen = np.empty((N, p - 1), np.int64)
    names = np.empty((p, c), np.int64)  # names[l, j]: C index of step l's j-th valid cell
    counts = np.empty(p, np.int64)
    back = np.empty((p, c), np.int64)  # back[l, j]: best previous cell (its j) of cell j
    where = np.empty((2, d, c))  # positions of the previous and this step's valid cells
    cost = np.empty((2, c))  # cheapest route to each of those cells
    for n in range(N):
        end = max(min(lengths[n], p), 2) - 1
        for step in range(1, end + 1):
            now = step % 2
            w = 0
            for f in range(c):
                if valid[n, step, order[f]]:
                    names[step, w] = order[f]
                    for a in range(d):
                        where[now, a, w] = base[n, step, a] + offsets[order[f], a]
                    w += 1
            counts[step] = w
            if step == 1:
                for j in range(w):
                    cost[1, j] = first[n, names[1, j]]
                continue
            was = 1 - now
            for j in range(w):
                best = np.inf
                arg = 0
                for i in range(counts[step - 1]):
                    move = 0.0
                    for a in range(d):
                        gap = where[now, a, j] - where[was, a, i]
                        move += gap * gap
                    value = cost[was, i] + move
                    if value < best:
                        best = value
                        arg = i
                cost[now, j] = best
                back[step, j] = arg
        final = cost[end % 2]
        cur = 0
        for j in range(1, counts[end]):
            if final[j] < final[cur]:
                cur = j
        total[n] = final[cur]
        for step in range(end, p):  # steps past the route's end repeat its last cell
            chosen[n, step - 1] = names[end, cur]
        for step in range(end, 1, -1):
            cur = back[step, cur]
            chosen[n, step - 2] = names[step - 1, cur]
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
