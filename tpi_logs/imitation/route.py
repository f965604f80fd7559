"""Minimum-energy route through the candidate clouds (paper, eqs 9-10).

The route takes one candidate per step, its first point fixed at the task start, and minimises
C = Σ_l |m'_l - m'_{l+1}|² (eq 9). Two methods:

* ``"dp"`` (default): the exact dynamic programme (Viterbi over steps), O(p·c²). It works in grid
  units, where every step after the first costs an integer; the first step's cost (from the
  sub-grid start) is rounded to a multiple of 2⁻²⁰ grid², so every sum is exact in float64 and ties
  are broken the same way however the work is arranged. Many routes at once run the min-plus step
  as d one-axis passes over the offset box (a distance transform: squared distances separate per
  axis), vectorised with the routes last; a few routes run it as one c×c reduction per step. Both
  give identical results: among equal-cost choices the first in Fortran order of the offsets.
* ``"single"``: the paper's single-pass rule (10): keep only the best point of the previous step
  and take the candidate nearest to it. It is greedy, O(p·c), and its cost is never below the DP's;
  it is worse when an early cheap step forces expensive later ones.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tpi_logs.errors import TpiError
from tpi_logs.imitation.cloud import Cloud

ROUTES = ("dp", "single")
_QUANTUM = 2.0**-20  # first-step costs are rounded to this (grid² units) to keep sums exact
_FAR = 1e300  # cost of a non-candidate box cell; finite so that 0·_FAR stays 0
_CHUNK = 4096  # routes per chunk of the axis passes (bounds memory)
_DIRECT_WORK = 40_000  # N·c² up to which the c×c reduction per step beats the axis passes


def route(
    cloud: Cloud, start: np.ndarray, *, method: str = "dp", lengths: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Route N clouds of p steps (``cloud.base`` (N, p, d)) from ``start`` (N, d).

    ``lengths`` (N,) gives each route's real number of steps when clouds are padded to a common
    p; steps past it are ignored. Returns the path (N, p, d) and its cost (N,) (eq 9, squared
    path units), padded steps repeating the last real point.
    """
    if method not in ROUTES:
        raise TpiError(f"route: unknown method {method!r}, expected one of {ROUTES}")
    N, p, d = cloud.base.shape
    start = np.asarray(start, dtype=float).reshape(N, d)
    lengths = np.full(N, p) if lengths is None else np.asarray(lengths)
    path = np.empty((N, p, d))
    path[:, 0] = start
    if p == 1:
        return path, np.zeros(N)
    offsets = cloud.offsets
    cells1 = cloud.base[:, 1, None, :] + offsets - start[:, None, :] / cloud.grid
    first = np.round(_norm2(cells1) / _QUANTUM) * _QUANTUM  # (N, c), grid² units
    invalid = ~cloud.valid  # (N, p, c)
    steps = np.diff(cloud.base, axis=1).astype(float)  # (N, p-1, d), integers
    solve = _single if method == "single" else _dp
    cost, cells = solve(first, steps, invalid, offsets, lengths)
    path[:, 1:] = cloud.grid * (cloud.base[:, 1:] + offsets[cells])
    last = np.minimum(lengths, p) - 1
    pad = np.arange(p)[None, :] > last[:, None]
    path[pad] = np.repeat(path[np.arange(N), last], p - 1 - last, axis=0)
    return path, cost * cloud.grid**2


def _norm2(x: np.ndarray) -> np.ndarray:
    """Squared norm over the last (short) axis, summed axis by axis: faster than ``sum(-1)``."""
    out = x[..., 0] ** 2
    for a in range(1, x.shape[-1]):
        out += x[..., a] ** 2
    return out


def _dp(first, steps, invalid, offsets, lengths) -> tuple[np.ndarray, np.ndarray]:
    """Exact Viterbi; returns the cost (N,) in grid² and the chosen cell (N, p-1) per step."""
    N, c = first.shape
    if N * c * c <= _DIRECT_WORK:
        return _dp_direct(first, steps, invalid, offsets, lengths)
    # Routes are independent: chunks bound the memory of the passes (back-pointers per step).
    parts = [
        _dp_passes(
            first[i : i + _CHUNK],
            steps[i : i + _CHUNK],
            invalid[i : i + _CHUNK],
            offsets,
            lengths[i : i + _CHUNK],
        )
        for i in range(0, N, _CHUNK)
    ]
    return np.concatenate([q[0] for q in parts]), np.concatenate([q[1] for q in parts])


def _dp_direct(first, steps, invalid, offsets, lengths) -> tuple[np.ndarray, np.ndarray]:
    """Few routes: the compiled kernel, over each step's valid cells in Fortran order."""
    order = np.lexsort(offsets.T)  # Fortran position → C index of the offsets
    # Cell positions relative to the route's first base point: integers, so every sum is exact.
    reach = np.zeros((*steps.shape[:2], steps.shape[2]))
    np.cumsum(steps, axis=1, out=reach)
    return _dp_kernel(
        first,
        reach,
        np.ascontiguousarray(invalid),
        np.ascontiguousarray(offsets.T, dtype=np.float64),
        order,
        np.maximum(lengths, 2).astype(np.int64) - 1,  # lengths <= p
    )


@njit(cache=True, nogil=True)
def _dp_kernel(first, reach, invalid, offsets, order, last):  # pragma: no cover - compiled
    """Viterbi per route over the valid cells only (invalid cells never win, so dropping them
    keeps the passes' tie-breaks): the first of equal-cost choices in Fortran order wins."""
    N, p, c = invalid.shape
    d = offsets.shape[0]
    total = np.empty(N)
    chosen = np.empty((N, p - 1), np.int64)
    names = np.empty((p, c), np.int64)  # names[l, j]: C index of step l's j-th valid cell
    counts = np.empty(p, np.int64)
    back = np.empty((p, c), np.int64)
    where = np.empty((2, d, c))  # positions of the previous and this step's valid cells
    cost = np.empty((2, c))
    for n in range(N):
        end = last[n]
        for step in range(1, end + 1):
            w = 0
            for f in range(c):
                if not invalid[n, step, order[f]]:
                    names[step, w] = order[f]
                    w += 1
            counts[step] = w
        for j in range(counts[1]):
            cost[1, j] = first[n, names[1, j]]
            for a in range(d):
                where[1, a, j] = reach[n, 0, a] + offsets[a, names[1, j]]
        for step in range(2, end + 1):
            old, new = (step - 1) % 2, step % 2
            for j in range(counts[step]):
                for a in range(d):
                    where[new, a, j] = reach[n, step - 1, a] + offsets[a, names[step, j]]
            for j in range(counts[step]):
                best = np.inf
                arg = 0
                for i in range(counts[step - 1]):
                    move = 0.0
                    for a in range(d):
                        gap = where[new, a, j] - where[old, a, i]
                        move += gap * gap
                    value = cost[old, i] + move
                    if value < best:
                        best = value
                        arg = i
                cost[new, j] = best
                back[step, j] = arg
        here = cost[end % 2]
        cur = 0
        for j in range(1, counts[end]):
            if here[j] < here[cur]:
                cur = j
        total[n] = here[cur]
        for step in range(end, p):  # steps past the route's end repeat its last cell
            chosen[n, step - 1] = names[end, cur]
        for step in range(end, 1, -1):
            cur = back[step, cur]
            chosen[n, step - 2] = names[step - 1, cur]
    return total, chosen


def _axis_costs(t: np.ndarray, side: np.ndarray) -> np.ndarray:
    """(S, S', N): (t + o - o')², the one-axis squared step between box cells o' → o."""
    return (t[None, None, :] + side[:, None, None] - side[None, :, None]) ** 2


def _relax(acc: np.ndarray, costs: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """One distance-transform pass: new[.., o, ..] = min_o' acc[.., o', ..] + costs[o, o'].

    ``acc`` is (S, ..., S, N), routes last so every inner loop runs over N; the relaxed spatial
    axis is ``axis``. Returns the new values and the first arg-min o' (int8), same layout.
    Branch-free on purpose: masked copies are slow on the random masks this produces.
    """
    S, N = costs.shape[0], costs.shape[-1]
    shape = (1,) * axis + (S,) + (1,) * (acc.ndim - axis - 2) + (N,)
    pick = [slice(None)] * acc.ndim
    out = np.empty(acc.shape)
    cand = np.empty(acc.shape)
    better = np.empty(acc.shape, bool)
    arg = np.zeros(acc.shape, np.int8)
    step = np.empty(acc.shape, np.int8)
    for j in range(S):
        pick[axis] = slice(j, j + 1)
        column = acc[tuple(pick)]  # a view, broadcast along the relaxed axis
        np.add(column, costs[:, j].reshape(shape), out=out if j == 0 else cand)
        if j:
            np.less(cand, out, out=better)
            np.minimum(out, cand, out=out)
            np.multiply(better, np.int8(j), out=step)
            np.maximum(arg, step, out=arg)  # j grows, so the last strict improvement wins
    return out, arg


def _dp_passes(first, steps, invalid, offsets, lengths) -> tuple[np.ndarray, np.ndarray]:
    """Many routes: d one-axis passes per step over the (S,)*d box, routes on the last axis."""
    N, p, c = invalid.shape
    d = offsets.shape[1]
    R = int(-offsets[0, 0])
    S = 2 * R + 1
    box = (S,) * d
    side = np.arange(-R, R + 1, dtype=float)
    out = np.moveaxis(invalid, (0, 1), (-1, 0)).reshape((p, *box, N))
    acc = np.maximum(first.T.reshape((*box, N)), out[1] * _FAR)
    back: list[list[np.ndarray]] = [[] for _ in range(p)]
    shortest = lengths.min()
    for step in range(2, p):
        t = steps[:, step - 1]
        new = acc
        for a in range(d):
            new, arg = _relax(new, _axis_costs(t[:, a], side), axis=a)
            back[step].append(arg)
        np.maximum(new, out[step] * _FAR, out=new)
        acc = new if step < shortest else np.where(step < lengths, new, acc)
    flat = acc.transpose((*range(d - 1, -1, -1), d)).reshape(c, N)  # Fortran order of cells
    best = flat.argmin(0)
    cost = flat[best, np.arange(N)]
    cur = np.stack(np.unravel_index(best, box, order="F"), axis=-1)  # (N, d) box indices
    rows = np.arange(N)
    cells = np.empty((N, p - 1), np.int64)
    for step in range(p - 1, 0, -1):
        cells[:, step - 1] = np.ravel_multi_index(cur.T, box)
        if step == 1:
            break
        prev = cur.copy()
        for a in range(d - 1, -1, -1):
            prev[:, a] = back[step][a][(*prev.T, rows)]
        cur = np.where((step < lengths)[:, None], prev, cur)
    return cost, cells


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
