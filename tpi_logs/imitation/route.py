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
from tpi_logs.compiled import compiled, on_warm_up, ready
from tpi_logs.imitation.cloud import Cloud, box_offsets

_QUANTUM = 2.0**-20  # first-step costs are rounded to this (grid² units) to keep sums exact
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
    first = (_first_costs if fast else _first_costs_numpy)(base, start, cloud.grid, offsets)
    if method == "dp":
        order = _fortran(cloud.half, d)
        dp = dp_kernel if fast else _dp_numpy
        cost, cells = dp(first, base, valid, offsets, order, lengths)
    else:
        steps = np.diff(base, axis=1).astype(float)  # (N, p-1, d), integers
        cost, cells = _single(first, steps, ~valid, offsets, lengths)
    assemble = _assemble if fast else _assemble_numpy
    path = assemble(base, cells, offsets, cloud.grid, start, lengths)
    return path, cost * cloud.grid**2


@cache
def _fortran(half: int, d: int) -> np.ndarray:
    """Fortran position → C index of the box offsets: the order of the DP's tie-breaks."""
    return np.lexsort(box_offsets(half, d).T)


@compiled
def _first_costs(base, start, grid, offsets):  # pragma: no cover - compiled
    """(N, c) squared steps from the sub-grid start to each cell of step 1, in grid² units,
    rounded to ``_QUANTUM`` so that every later sum is exact."""
    N = start.shape[0]
    out = np.empty((N, offsets.shape[0]))
    for n in range(N):
        first_row(base[n, 1], start[n], grid, offsets, out[n])
    return out


@compiled
def first_row(cell, start, grid, offsets, out):  # pragma: no cover - compiled
    """``out`` (c,): squared steps, in grid² rounded to ``_QUANTUM``, from ``start`` (d,) to the
    box cells around ``cell`` (d,) (step 1's base)."""
    c, d = offsets.shape
    for j in range(c):
        total = 0.0
        for a in range(d):
            gap = (cell[a] + offsets[j, a]) - start[a] / grid
            total += gap * gap
        out[j] = np.rint(total / _QUANTUM) * _QUANTUM


def _first_costs_numpy(base, start, grid, offsets):
    """``_first_costs`` in numpy: the same operations in the same order."""
    total = np.zeros((len(start), len(offsets)))
    for a in range(start.shape[1]):
        gap = (base[:, 1, None, a] + offsets[None, :, a]) - start[:, None, a] / grid
        total += gap * gap
    return np.rint(total / _QUANTUM) * _QUANTUM


@compiled
def _assemble(base, cells, offsets, grid, start, lengths):  # pragma: no cover - compiled
    """The path (N, p, d): the start, then each step's chosen cell (``cells`` (N, p-1)); steps
    past a route's end repeat its last real point."""
    N, p, d = base.shape
    path = np.empty((N, p, d))
    for n in range(N):
        assemble_row(base[n], cells[n], offsets, grid, start[n], lengths[n], path[n])
    return path


@compiled
def assemble_row(base, cells, offsets, grid, start, length, path):  # pragma: no cover
    """One route of ``_assemble`` into ``path`` (p, d)."""
    p, d = base.shape
    last = min(length, p) - 1
    path[0] = start
    for step in range(1, last + 1):
        for a in range(d):
            path[step, a] = grid * (base[step, a] + offsets[cells[step - 1], a])
    for step in range(last + 1, p):
        path[step] = path[last]


def _assemble_numpy(base, cells, offsets, grid, start, lengths):
    """``_assemble`` in numpy."""
    N, p, _ = base.shape
    path = np.empty(base.shape)
    path[:, 0] = start
    path[:, 1:] = grid * (base[:, 1:] + offsets[cells])
    last = np.minimum(lengths, p) - 1
    pad = np.arange(p)[None, :] > last[:, None]
    path[pad] = np.repeat(path[np.arange(N), last], p - 1 - last, axis=0)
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

    Returns the cost (N,) in grid² and the chosen cell (N, p-1) per step (``dp_row``)."""
    N, p, c = valid.shape
    total = np.empty(N)
    chosen = np.empty((N, p - 1), np.int64)
    work = dp_work(p, c, offsets.shape[1])
    names, counts = work[0], work[1]
    for n in range(N):
        for step in range(p):
            w = 0
            for f in range(c):
                if valid[n, step, order[f]]:
                    names[step, w] = order[f]
                    w += 1
            counts[step] = w
        total[n] = dp_row(first[n], base[n], offsets, lengths[n], chosen[n], work)
    return total, chosen


@compiled
def dp_work(p, c, d):  # pragma: no cover - compiled
    """Scratch arrays of ``dp_row`` for routes of up to p steps over c box cells; the caller
    fills the first two, ``names`` (p, c) and ``counts`` (p,): the C indices of each step's
    valid cells in Fortran order, and how many there are."""
    names = np.empty((p, c), np.int64)
    counts = np.empty(p, np.int64)
    back = np.empty((p, c), np.int64)  # back[l, j]: best previous cell (its j) of cell j
    where = np.empty((2, d, c))  # offsets of the previous and this step's valid cells
    cost = np.empty((2, c))  # cheapest route to each of those cells
    best = np.empty(c)
    arg = np.empty(c)  # float, so that the relaxation's selects vectorise
    norm = np.empty(c)  # squared length of each cell offset of this step
    return names, counts, back, where, cost, best, arg, norm


@compiled
def dp_row(first, base, offsets, length, chosen, work):  # pragma: no cover - compiled
    """Exact Viterbi of one route: ``first`` (c,) step-1 costs, ``base`` (p, d), each step's
    valid cells in ``work`` (``dp_work``); writes the chosen cell of each step into ``chosen``
    (p-1,) and returns the cost (grid²).

    Cells are taken in Fortran order (invalid cells never win, so dropping them keeps the
    tie-breaks: among equal costs the first in Fortran order wins). The relaxation runs
    previous cell by previous cell over all cells of the step, a strict ``<`` keeping the first
    minimum (branch-free selects). Cell positions are integers (grid units), so every sum is
    exact."""
    names, counts, back, where, cost, best, arg, norm = work
    p = base.shape[0]
    d = offsets.shape[1]
    end = max(min(length, p), 2) - 1
    for step in range(1, end + 1):
        now = step % 2
        was = 1 - now
        w = counts[step]
        for j in range(w):
            for a in range(d):
                where[now, a, j] = offsets[names[step, j], a]
        if step == 1:
            for j in range(w):
                cost[1, j] = first[names[1, j]]
            continue
        for j in range(w):
            best[j] = np.inf
        # |q + e|² = |q|² + |e|² + 2 q·e for this step's cell q and e = Δ - previous cell: all
        # integers (the costs multiples of 2⁻²⁰), so the regrouped sums are exact too.
        for j in range(w):
            total = 0.0
            for a in range(d):
                total += where[now, a, j] * where[now, a, j]
            norm[j] = total
        if d == 2:
            e0s = base[step, 0] - base[step - 1, 0]
            e1s = base[step, 1] - base[step - 1, 1]
            for i in range(counts[step - 1]):
                fi = float(i)
                e0 = e0s - where[was, 0, i]
                e1 = e1s - where[was, 1, i]
                h = cost[was, i] + (e0 * e0 + e1 * e1)
                f0, f1 = 2.0 * e0, 2.0 * e1
                for j in range(w):
                    v = h + norm[j] + (f0 * where[now, 0, j] + f1 * where[now, 1, j])
                    was_best = best[j]
                    better = v < was_best
                    best[j] = v if better else was_best
                    arg[j] = fi if better else arg[j]
        else:
            e0s = base[step, 0] - base[step - 1, 0]
            e1s = base[step, 1] - base[step - 1, 1]
            e2s = base[step, 2] - base[step - 1, 2]
            for i in range(counts[step - 1]):
                fi = float(i)
                e0 = e0s - where[was, 0, i]
                e1 = e1s - where[was, 1, i]
                e2 = e2s - where[was, 2, i]
                h = cost[was, i] + (e0 * e0 + e1 * e1 + e2 * e2)
                f0, f1, f2 = 2.0 * e0, 2.0 * e1, 2.0 * e2
                for j in range(w):
                    v = (
                        h
                        + norm[j]
                        + (f0 * where[now, 0, j] + f1 * where[now, 1, j] + f2 * where[now, 2, j])
                    )
                    was_best = best[j]
                    better = v < was_best
                    best[j] = v if better else was_best
                    arg[j] = fi if better else arg[j]
        for j in range(w):
            cost[now, j] = best[j]
            back[step, j] = np.int64(arg[j])
    final = end % 2
    cur = 0
    for j in range(1, counts[end]):
        if cost[final, j] < cost[final, cur]:
            cur = j
    total = cost[final, cur]
    for step in range(end, p):  # steps past the route's end repeat its last cell
        chosen[step - 1] = names[end, cur]
    for step in range(end, 1, -1):
        cur = back[step, cur]
        chosen[step - 2] = names[step - 1, cur]
    return total


def _dp_numpy(first, base, valid, offsets, order, lengths) -> tuple[np.ndarray, np.ndarray]:
    """``dp_kernel`` in numpy, for a few routes: one min-plus reduction per step over each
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
    for step in range(2, int(ends.max()) + 1):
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


def _warm_up() -> None:
    """Compile (or load from numba's cache) the route kernels on a tiny problem."""
    cloud_base = np.zeros((1, 3, 2), np.int64)
    valid = np.ones((1, 3, 9), bool)
    offsets = box_offsets(1, 2)
    start = np.zeros((1, 2))
    lengths = np.full(1, 3, np.int64)
    first = _first_costs(cloud_base, start, 1.0, offsets)
    _, cells = dp_kernel(first, cloud_base, valid, offsets, _fortran(1, 2), lengths)
    _assemble(cloud_base, cells, offsets, 1.0, start, lengths)


on_warm_up(_warm_up)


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
