"""Minimum-energy route through the candidate clouds (paper, eqs 9-10).

The route takes one candidate per step, its first point fixed at the task start, and minimises
C = Σ_l |m'_l - m'_{l+1}|² (eq 9). Two solvers:

* ``"dp"`` (default): the exact dynamic programme (Viterbi over steps). Because candidates lie on
  a lattice and the step cost is a squared Euclidean distance, the c×c min-plus product of each
  step separates into d one-axis passes over the offset box (a distance transform), which is
  exact and costs O(p·d·S^(d+1)) instead of O(p·S^(2d)); it runs vectorised across routes.
* ``"single"``: the paper's single-pass rule (10): keep only the best point of the previous step
  and pick the candidate nearest to it. It is greedy, O(p·c), and its cost is never below the DP's;
  it can be worse when an early cheap step forces expensive later ones.
"""

from __future__ import annotations

import numpy as np

from tpi_logs.errors import TpiError
from tpi_logs.imitation.cloud import Cloud

ROUTES = ("dp", "single")
_FAR = 1e300  # cost of a non-candidate box cell; finite so that 0·_FAR stays 0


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
    base = cloud.base
    N, p, d = base.shape
    start = np.asarray(start, dtype=float).reshape(N, d)
    lengths = np.full(N, p) if lengths is None else np.asarray(lengths)
    path = np.empty((N, p, d))
    path[:, 0] = start
    if p == 1:
        return path, np.zeros(N)
    solve = _dp if method == "dp" else _single
    cost = solve(cloud, start, lengths, path)
    last = np.minimum(lengths, p) - 1
    pad = np.arange(p)[None, :] > last[:, None]
    path[pad] = np.repeat(path[np.arange(N), last], p - 1 - last, axis=0)
    return path, cost


def _axis_costs(t: np.ndarray, side: np.ndarray, g2: float) -> np.ndarray:
    """(S, S', N): g²·(t + o - o')², the one-axis squared step between box cells o' → o."""
    return g2 * (t[None, None, :] + side[:, None, None] - side[None, :, None]) ** 2


def _min0(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum and first arg-min over axis 0, by an unrolled loop (fast for a short axis 0)."""
    best = x[0].copy()
    arg = np.zeros(best.shape, np.int64)
    better = np.empty(best.shape, bool)
    for j in range(1, len(x)):
        np.less(x[j], best, out=better)
        np.minimum(best, x[j], out=best)
        np.maximum(arg, better * j, out=arg)  # j grows, so the last improvement wins
    return best, arg


def _relax(acc: np.ndarray, costs: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """One distance-transform pass: new[.., o, ..] = min_o' acc[.., o', ..] + costs[o, o'].

    ``acc`` is (S, ..., S, N), routes last so every inner loop runs over N; the relaxed spatial
    axis is ``axis``. Returns the new values and the arg-min o' (int8), same layout.
    """
    S = costs.shape[0]
    shape = (1,) * axis + (S,) + (1,) * (acc.ndim - axis - 2) + (costs.shape[-1],)
    pick = [slice(None)] * acc.ndim
    out = np.empty(acc.shape, acc.dtype)
    cand = np.empty(acc.shape, acc.dtype)
    better = np.empty(acc.shape, bool)
    arg = np.zeros(acc.shape, np.int8)
    step = np.empty(acc.shape, np.int8)
    for j in range(S):
        pick[axis] = slice(j, j + 1)
        column = acc[tuple(pick)]  # a view, broadcast along the relaxed axis
        np.add(column, costs[:, j].reshape(shape), out=out if j == 0 else cand)
        if j:  # branch-free: masked copies are slow on random masks
            np.less(cand, out, out=better)
            np.minimum(out, cand, out=out)
            np.multiply(better, np.int8(j), out=step)
            np.maximum(arg, step, out=arg)  # j grows, so the last improvement wins
    return out, arg


def _dp(cloud: Cloud, start: np.ndarray, lengths: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Exact Viterbi by separable passes; fills ``path`` and returns the minimum cost."""
    g = cloud.grid
    N, p, d = cloud.base.shape
    R = cloud.half
    S = 2 * R + 1
    side = np.arange(-R, R + 1, dtype=float)
    base = np.ascontiguousarray(cloud.base.transpose(1, 2, 0))  # (p, d, N)
    invalid = ~np.moveaxis(cloud.valid, (0, 1), (-1, 0)).reshape((p,) + (S,) * d + (N,))
    acc = np.zeros((S,) * d + (N,))
    for a in range(d):  # step 1: squared distance from the fixed start
        e = (g * (base[1, a] + side[:, None]) - start[None, :, a]) ** 2  # (S, N)
        acc = acc + e.reshape((1,) * a + (S,) + (1,) * (d - a - 1) + (N,))
    np.maximum(acc, invalid[1] * _FAR, out=acc)
    back: list[list[np.ndarray]] = [[] for _ in range(p)]
    g2 = g * g
    shortest = lengths.min()
    for step in range(2, p):
        t = (base[step] - base[step - 1]).astype(float)
        new = acc
        for a in range(d):
            new, arg = _relax(new, _axis_costs(t[a], side, g2), axis=a)
            back[step].append(arg)
        np.maximum(new, invalid[step] * _FAR, out=new)  # branch-free "= inf"
        acc = new if step < shortest else np.where(step < lengths, new, acc)
    cost, best = _min0(acc.reshape(-1, N))
    cur = np.stack(np.unravel_index(best, (S,) * d), axis=-1)  # (N, d) box indices
    rows = np.arange(N)
    for step in range(p - 1, 0, -1):
        path[:, step] = g * (base[step].T + cur - R)
        if step == 1:
            break
        prev = cur.copy()
        for a in range(d - 1, -1, -1):
            prev[:, a] = back[step][a][(*prev.T, rows)]
        cur = np.where((step < lengths)[:, None], prev, cur)
    return cost


def _single(cloud: Cloud, start: np.ndarray, lengths: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The paper's single pass (10): each step takes the candidate nearest the previous point."""
    g = cloud.grid
    N, p, d = cloud.base.shape
    R = cloud.half
    S = 2 * R + 1
    side = np.arange(-R, R + 1, dtype=float)
    base = np.ascontiguousarray(cloud.base.transpose(1, 2, 0))  # (p, d, N)
    invalid = ~np.moveaxis(cloud.valid, (0, 1), (-1, 0))  # (p, S**d, N)
    cost = np.zeros(N)
    prev = start.T.copy()  # (d, N)
    for step in range(1, p):
        cells = g * (base[step][:, None, :] + side[None, :, None])  # (d, S, N)
        sq = np.zeros((S,) * d + (N,))
        for a in range(d):
            e = (cells[a] - prev[a]) ** 2
            sq = sq + e.reshape((1,) * a + (S,) + (1,) * (d - a - 1) + (N,))
        sq = np.maximum(sq.reshape(-1, N), invalid[step] * _FAR)
        best, j = _min0(sq)
        cur = np.stack(np.unravel_index(j, (S,) * d))  # (d, N)
        active = step < lengths
        cost += np.where(active, best, 0.0)
        prev = np.where(active, np.take_along_axis(cells, cur[:, None, :], 1)[:, 0], prev)
        path[:, step] = prev.T
    return cost
