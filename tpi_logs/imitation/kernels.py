"""Every compiled kernel of the planner: the route's DP and taut string, fusion's time warping,
and the plan core behind ``fast.solve``.

They live in one module on purpose: numba's on-disk cache checks only the source file of the
function it loads, while a kernel's cached machine code contains the kernels it calls; with
all of them in one file, changing any one invalidates every kernel that could contain it.

``python_twin()`` runs the same functions as plain Python, for the first plans of a process
while numba compiles them in the background (``tpi_logs.compiled.ready``): the same operations
in the same order on IEEE doubles (numba contracts no multiply-adds and reorders no sums
without ``fastmath``; ``math.log`` is the C library's in both), so the results are the same
bits, however long the compilation takes (tests/imitation/test_fast.py checks it).
"""

from __future__ import annotations

import math
import types
from functools import cache

import numpy as np

from tpi_logs.compiled import compiled, on_warm_up, twins

QUANTUM = 2.0**-20  # first-step costs are rounded to this (grid² units) to keep sums exact
_REGULAR = 1e-6  # relative pair distance and singular value bound that are surely regular
_HUGE = 2.0**52  # grid coordinates beyond this are refused by candidate_cloud


@compiled(defer=True)
def first_costs(base, start, grid, offsets):  # pragma: no cover - compiled
    """(N, c) squared steps from the sub-grid start to each cell of step 1, in grid² units,
    rounded to ``QUANTUM`` so that every later sum is exact."""
    N = start.shape[0]
    out = np.empty((N, offsets.shape[0]))
    for n in range(N):
        first_row(base[n, 1], start[n], grid, offsets, out[n])
    return out


@compiled(defer=True)
def first_row(cell, start, grid, offsets, out):  # pragma: no cover - compiled
    """``out`` (c,): squared steps, in grid² rounded to ``QUANTUM``, from ``start`` (d,) to the
    box cells around ``cell`` (d,) (step 1's base)."""
    c, d = offsets.shape
    for j in range(c):
        total = 0.0
        for a in range(d):
            gap = (cell[a] + offsets[j, a]) - start[a] / grid
            total += gap * gap
        out[j] = np.rint(total / QUANTUM) * QUANTUM


@compiled(defer=True)
def assemble(base, cells, offsets, grid, start, lengths):  # pragma: no cover - compiled
    """The path (N, p, d): the start, then each step's chosen cell (``cells`` (N, p-1)); steps
    past a route's end repeat its last real point."""
    N, p, d = base.shape
    path = np.empty((N, p, d))
    for n in range(N):
        assemble_row(base[n], cells[n], offsets, grid, start[n], lengths[n], path[n])
    return path


@compiled(defer=True)
def assemble_row(base, cells, offsets, grid, start, length, path):  # pragma: no cover
    """One route of ``_assemble`` into ``path`` (p, d)."""
    p, d = base.shape
    last = min(length, p) - 1
    for a in range(d):  # element by element: an array assignment compiles numba's shape checks
        path[0, a] = start[a]
    for step in range(1, last + 1):
        for a in range(d):
            path[step, a] = grid * (base[step, a] + offsets[cells[step - 1], a])
    for step in range(last + 1, p):
        for a in range(d):
            path[step, a] = path[last, a]


@compiled(defer=True)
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
    d = offsets.shape[1]
    total = np.empty(N)
    chosen = np.empty((N, p - 1), np.int64)
    work = dp_work(p, c, d)
    counts, where = work[0], work[1]
    for n in range(N):
        for step in range(p):
            w = 0
            for f in range(c):
                if valid[n, step, order[f]]:
                    for a in range(d):
                        where[step, a, w] = offsets[order[f], a]
                    w += 1
            counts[step] = w
        total[n] = dp_row(first[n], base[n], -offsets[0, 0], lengths[n], chosen[n], work)
    return total, chosen


@compiled(defer=True)
def dp_work(p, c, d):  # pragma: no cover - compiled
    """Scratch arrays of ``dp_row`` for routes of up to p steps over c box cells; the caller
    fills the first two, ``counts`` (p,) and ``where`` (p, d, c): how many valid cells each
    step has and their offsets from the step's base (grid units, as floats), in Fortran order."""
    counts = np.empty(p, np.int64)
    where = np.empty((p, d, c))
    cost = np.empty((p, c))  # cost[l, j]: cheapest route to step l's valid cell j
    lift = np.empty(c)  # the previous cells' cost + |gap|² (expanded form)
    slope = np.empty((d, c))  # the previous cells' 2·gap (expanded form)
    best = np.empty(c)
    return counts, where, cost, lift, slope, best


@compiled(defer=True)
def dp_row(first, base, half, length, chosen, work):  # pragma: no cover - compiled
    """Exact Viterbi of one route: ``first`` (c,) step-1 costs, ``base`` (p, d), each step's
    valid cells in ``work`` (``dp_work``; offsets within ``half`` grid steps); writes the chosen
    cell of each step into ``chosen`` (p-1,) and returns the cost (grid²).

    The forward pass keeps only each cell's cheapest cost; the route is then traced back from
    the cheapest last cell (the first in Fortran order on ties), each step taking the first
    previous cell in Fortran order whose cost plus squared step equals the cell's cost: the
    first minimum, as a strict ``<`` over the previous cells in that order would keep.

    Cell positions are integers (grid units) and first-step costs multiples of ``QUANTUM``, so
    while every cost stays below 2**32 grid² (a bound checked per route, as ``route._dp_numpy``
    does) every sum is exact, in any order: the relaxation then takes the expanded form
    |b + e - a|² = |b|² + b·2(e - a) + |e - a|² (a, b the previous and this step's offsets,
    e the step between their bases) over four previous cells per pass, its minimum plus |b|²
    equal bit for bit to the difference form that the trace back recomputes. A route beyond
    the bound relaxes in the difference form, which the trace back repeats operation for
    operation."""
    counts, where, cost = work[:3]
    S = 2 * half + 1
    p, d = base.shape
    end = max(min(length, p), 2) - 1
    top = 0.0
    for j in range(counts[1]):
        cost[1, j] = first[cell_index(where, 1, j, S, half)]
        top = max(top, cost[1, j])
    jump = 0
    for step in range(2, end + 1):
        for a in range(d):
            jump = max(jump, abs(base[step, a] - base[step - 1, a]))
    reach = float(jump + 2 * half)
    expanded = top + (p + 3) * d * reach * reach < 2.0**32
    if expanded:
        relax_expanded(base, end, work)
    else:
        relax_difference(base, end, work)
    cur = 0
    for j in range(1, counts[end]):
        if cost[end, j] < cost[end, cur]:
            cur = j
    total = cost[end, cur]
    last = cell_index(where, end, cur, S, half)
    for step in range(end, p):  # steps past the route's end repeat its last cell
        chosen[step - 1] = last
    for step in range(end, 1, -1):
        want = cost[step, cur]
        e0 = float(base[step, 0] - base[step - 1, 0])
        e1 = float(base[step, 1] - base[step - 1, 1])
        e2 = float(base[step, 2] - base[step - 1, 2]) if d == 3 else 0.0
        for i in range(counts[step - 1]):
            g0 = where[step, 0, cur] + (e0 - where[step - 1, 0, i])
            g1 = where[step, 1, cur] + (e1 - where[step - 1, 1, i])
            v = cost[step - 1, i] + g0 * g0 + g1 * g1
            if d == 3:
                g2 = where[step, 2, cur] + (e2 - where[step - 1, 2, i])
                v += g2 * g2
            if v == want:
                cur = i
                break
        chosen[step - 2] = cell_index(where, step - 1, cur, S, half)
    return total


@compiled(defer=True, inline="always")  # one copy per call site: no literal-typed specialisations
def cell_index(where, step, j, S, half):  # pragma: no cover - compiled
    """The C index in the box of ``S``**d cells of ``step``'s valid cell ``j``, whose offsets
    ``where[step, :, j]`` (grid steps) lie within ``half`` of the box's centre."""
    at = 0
    for a in range(where.shape[1]):
        at = at * S + int(where[step, a, j]) + half
    return at


@compiled(defer=True, fastmath={"contract"})
def relax_expanded(base, end, work):  # pragma: no cover - compiled
    """``dp_row``'s forward pass in the expanded form, for routes within its exactness bound:
    every product and sum is exact, so fused multiply-adds (allowed here) give the same bits."""
    counts, where, cost, lift, slope, best = work
    d = base.shape[1]
    for step in range(2, end + 1):
        w, wp = counts[step], counts[step - 1]
        e0 = float(base[step, 0] - base[step - 1, 0])
        e1 = float(base[step, 1] - base[step - 1, 1])
        e2 = float(base[step, 2] - base[step - 1, 2]) if d == 3 else 0.0
        for j in range(w):
            best[j] = np.inf
        for i in range(wp):
            g0 = e0 - where[step - 1, 0, i]
            g1 = e1 - where[step - 1, 1, i]
            slope[0, i] = 2.0 * g0
            slope[1, i] = 2.0 * g1
            sq = g0 * g0 + g1 * g1
            if d == 3:
                g2 = e2 - where[step - 1, 2, i]
                slope[2, i] = 2.0 * g2
                sq += g2 * g2
            lift[i] = cost[step - 1, i] + sq
        for i in range(0, wp, 4):  # the last pass repeats the last cell to fill four
            i1, i2, i3 = min(i + 1, wp - 1), min(i + 2, wp - 1), min(i + 3, wp - 1)
            l0, l1, l2, l3 = lift[i], lift[i1], lift[i2], lift[i3]
            p0, p1, p2, p3 = slope[0, i], slope[0, i1], slope[0, i2], slope[0, i3]
            q0, q1, q2, q3 = slope[1, i], slope[1, i1], slope[1, i2], slope[1, i3]
            if d == 2:
                for j in range(w):
                    x, y = where[step, 0, j], where[step, 1, j]
                    v0 = l0 + x * p0 + y * q0
                    v1 = l1 + x * p1 + y * q1
                    v2 = l2 + x * p2 + y * q2
                    v3 = l3 + x * p3 + y * q3
                    v0 = v1 if v1 < v0 else v0
                    v2 = v3 if v3 < v2 else v2
                    v0 = v2 if v2 < v0 else v0
                    top = best[j]
                    best[j] = v0 if v0 < top else top
            else:
                r0, r1, r2, r3 = slope[2, i], slope[2, i1], slope[2, i2], slope[2, i3]
                for j in range(w):
                    x, y, z = where[step, 0, j], where[step, 1, j], where[step, 2, j]
                    v0 = l0 + x * p0 + y * q0 + z * r0
                    v1 = l1 + x * p1 + y * q1 + z * r1
                    v2 = l2 + x * p2 + y * q2 + z * r2
                    v3 = l3 + x * p3 + y * q3 + z * r3
                    v0 = v1 if v1 < v0 else v0
                    v2 = v3 if v3 < v2 else v2
                    v0 = v2 if v2 < v0 else v0
                    top = best[j]
                    best[j] = v0 if v0 < top else top
        for j in range(w):
            norm = where[step, 0, j] * where[step, 0, j] + where[step, 1, j] * where[step, 1, j]
            if d == 3:
                norm += where[step, 2, j] * where[step, 2, j]
            cost[step, j] = best[j] + norm


@compiled(defer=True)
def relax_difference(base, end, work):  # pragma: no cover - compiled
    """``dp_row``'s forward pass in the difference form (any route; the trace back repeats its
    operations)."""
    counts, where, cost, best = work[0], work[1], work[2], work[5]
    d = base.shape[1]
    for step in range(2, end + 1):
        w, wp = counts[step], counts[step - 1]
        e0 = float(base[step, 0] - base[step - 1, 0])
        e1 = float(base[step, 1] - base[step - 1, 1])
        e2 = float(base[step, 2] - base[step - 1, 2]) if d == 3 else 0.0
        for j in range(w):
            best[j] = np.inf
        for i in range(wp):
            ci = cost[step - 1, i]
            a0 = e0 - where[step - 1, 0, i]
            a1 = e1 - where[step - 1, 1, i]
            if d == 2:
                for j in range(w):
                    g0, g1 = where[step, 0, j] + a0, where[step, 1, j] + a1
                    v = ci + g0 * g0 + g1 * g1
                    top = best[j]
                    best[j] = v if v < top else top
            else:
                a2 = e2 - where[step - 1, 2, i]
                for j in range(w):
                    g0, g1, g2 = (
                        where[step, 0, j] + a0,
                        where[step, 1, j] + a1,
                        where[step, 2, j] + a2,
                    )
                    v = ci + g0 * g0 + g1 * g1 + g2 * g2
                    top = best[j]
                    best[j] = v if v < top else top
        for j in range(w):
            cost[step, j] = best[j]


@compiled(defer=True)
def plan_kernel(  # pragma: no cover - compiled
    reals, tracks, base, valid, lo, hi, paths, path_of, lengths, sources, targets, counts,
    shifts, shift_of, starts, lam, linear, room, grid, grid2, offsets, order, blend_of,
    blend_rate, blend_width, template_of, taut,
):  # fmt: skip
    """``solve``'s kernel for items ``lo`` to ``hi`` - 1 (two threads take disjoint ranges);
    item b's template path is ``paths[path_of[b]]``; ``room`` is the squared radius in grid
    steps (times 1 + 1e-12).

    Consecutive items with the same ``template_of`` (>= 0; the caller's promise that their
    template paths and control points are the same) share what depends on the template alone:
    the fit's elimination (``gauss_lu``), the kernel values of the path points (``warp_steps``)
    and the blend weights (``blend_weights``); the same numbers, computed once.

    It writes into four zeroed arrays (``fast.Solution``): ``reals`` (n, 2d + 3 + (2K + d)d + 2m)
    each item's warp, costs and ok flag, ``tracks`` (4, n, P, m, d) the warped paths, the
    routes, the blend corrections and, with ``taut``, the routes' taut paths (``route.taut`` with
    each route's end held nearest its warped end), and the clouds ``base`` (n, m, P, d) and
    ``valid`` (n, m, P, c)."""
    P, m, d = paths.shape[1:]
    K = sources.shape[1]
    c = offsets.shape[0]
    mapped, routed, correction, tight = tracks[0], tracks[1], tracks[2], tracks[3]
    lo_s, hi_s, out_s = np.empty(P), np.empty(P), np.empty(P)
    work = dp_work(P, c, d)
    valid_counts, where = work[0], work[1]
    first = np.empty(c)
    chosen = np.empty(max(P - 1, 1), np.int64)
    track = np.empty((P, d))
    start = np.empty(d)
    system = np.empty((K + d + 1, K + d + 1))
    rhs = np.empty((K + d + 1, d))
    phi = np.empty((K, K))
    x = np.empty(d)
    half = -offsets[0, 0]
    sq = np.empty((d + 1, 2 * half + 1))
    piv = np.empty(K + d + 1, np.int64)
    mult = np.empty((K + d + 1, K + d + 1))
    memo = np.zeros(2)  # the prepared template's scale and whether it is regular
    centre_t = np.empty(d)
    control_t = np.empty((K, d))
    phis = np.empty((P, m, K))
    weights_t = np.empty((m, 2, P))
    fitted_t = warped_t = blended_t = -1  # the template each cache holds
    for b in range(lo, hi):
        k = counts[b]
        t = template_of[b]
        path_b = paths[path_of[b]]  # the item's template path (P, m, d)
        row = reals[b]
        centre_b = row[:d]
        control_b = row[d + 1 : d + 1 + K * d].reshape((K, d))
        weights_b = row[d + 1 + K * d : d + 1 + 2 * K * d].reshape((K, d))
        at = d + 1 + 2 * K * d
        affine_b = row[at : at + (d + 1) * d].reshape((d + 1, d))
        at += (d + 1) * d
        fresh = t < 0 or t != fitted_t
        fitted_t = t
        s, e, fitted = fit_one(
            sources[b], targets[b], k, lam, linear, centre_t, control_t, weights_b, affine_b,
            system, rhs, phi, piv, mult, memo, fresh,
        )  # fmt: skip
        if not fitted:
            continue
        for a in range(d):  # element by element (no array assignment: see assemble_row)
            centre_b[a] = centre_t[a]
            for i in range(k):
                control_b[i, a] = control_t[i, a]
        row[d], row[at] = s, e  # scale, bending energy
        p = min(lengths[b], P)
        good = True
        mapped_b = mapped[b]
        fresh = t < 0 or t != warped_t
        warped_t = t
        for mk in range(m):  # every marker's warp first: the kernel values are then all known
            warp_steps(
                path_b, p, mk, centre_b, s, x, control_b, weights_b, affine_b, k, linear,
                mapped_b, phis, fresh,
            )  # fmt: skip
        if blend_of[b] and (t < 0 or t != blended_t):
            blended_t = t
            for mk in range(m):
                blend_weights(path_b, p, mk, blend_rate, blend_width, weights_t[mk])
        for mk in range(m):
            base_r, valid_r = base[b, mk], valid[b, mk]
            if blend_of[b]:
                blend_apply(path_b, mapped_b, correction[b], p, mk, weights_t[mk])
            if shift_of[b] >= 0:
                for step in range(p):
                    for a in range(d):
                        mapped_b[step, mk, a] += shifts[shift_of[b], step, mk, a]
            good = cloud_steps(
                mapped_b, p, mk, grid, room, half, base_r, valid_r, valid_counts, where, sq
            )
            if not good:
                break
            for step in range(p, P):  # padded steps repeat the last real one
                for a in range(d):
                    mapped[b, step, mk, a] = mapped[b, p - 1, mk, a]
                    base[b, mk, step, a] = base[b, mk, p - 1, a]
                for j in range(c):
                    valid[b, mk, step, j] = valid[b, mk, p - 1, j]
            known = True
            for a in range(d):
                known &= not np.isnan(starts[b, mk, a])
            for a in range(d):
                start[a] = starts[b, mk, a] if known else mapped[b, 0, mk, a]
            if P == 1:
                for a in range(d):
                    routed[b, 0, mk, a] = start[a]
                    tight[b, 0, mk, a] = start[a]
                continue
            first_row(base[b, mk, 1], start, grid, offsets, first)
            total = dp_row(first, base[b, mk], half, lengths[b], chosen, work)
            row[at + 1 + mk] = total * grid2  # cost
            assemble_row(base[b, mk], chosen, offsets, grid, start, lengths[b], track)
            for step in range(P):
                for a in range(d):
                    routed[b, step, mk, a] = track[step, a]
            if taut:
                taut_route(track, mapped_b, mk, lengths[b], grid, tight[b], lo_s, hi_s, out_s)
                total = 0.0  # the energy in step order, as _taut_padded sums it
                for step in range(P - 1):
                    gap2 = 0.0
                    for a in range(d):
                        v = tight[b, step + 1, mk, a] - tight[b, step, mk, a]
                        gap2 += v * v
                    total += gap2
                row[at + 1 + m + mk] = total
        if good:
            row[at + 1 + 2 * m] = 1.0  # ok


@compiled(defer=True, inline="always")
def phi_of(sq, linear):  # pragma: no cover - compiled
    """The kernel φ from a squared distance: r² log r = ½ r² log r², or -r (``warp._kernel``)."""
    if linear:
        return -math.sqrt(sq)
    return math.log(sq + 1e-300) * sq * 0.5


@compiled(defer=True)
def fit_one(  # pragma: no cover - compiled
    src, dst, k, lam, linear, centre, x, w, aff, system, rhs, phi, piv, mult, memo, fresh
):  # fmt: skip
    """Fit one regular warp (``warp.fit_warps``): writes ``centre`` (d,), the normalised points
    ``x`` (k, d), ``w`` (k, d) and ``aff`` (d+1, d); returns (scale, bending energy, fitted),
    fitted False when the points are not surely regular or the system is singular.

    ``fresh`` False reuses the previous call's template work (``centre``, ``x``, ``phi``, the
    elimination in ``system``, ``piv``, ``mult``; ``memo`` its scale and regularity): the same
    template points and λ, other task points."""
    d = src.shape[1]
    size = k + d + 1
    if fresh:
        memo[0] = prepare_fit(src, k, lam, linear, centre, x, system, phi, piv, mult)
        memo[1] = memo[0] > 0
    s = memo[0]
    if not memo[1]:
        return abs(s), 0.0, False
    for i in range(size):
        for a in range(d):
            rhs[i, a] = dst[i, a] if i < k else 0.0
    if not gauss_solve(system, rhs, size, piv, mult):
        return s, 0.0, False
    for i in range(k):
        for a in range(d):
            w[i, a] = rhs[i, a]
    for r in range(d + 1):
        for a in range(d):
            aff[r, a] = rhs[k + r, a]
    bend = 0.0
    for a in range(d):
        for i in range(k):
            row = 0.0
            for j in range(k):
                row += phi[i, j] * w[j, a]
            bend += w[i, a] * row
    bend /= s if linear else s**2
    return s, max(bend, 0.0), True


@compiled(defer=True)
def prepare_fit(src, k, lam, linear, centre, x, system, phi, piv, mult):  # pragma: no cover
    """The template's part of ``fit_one``: centre, normalised points, regularity, the system of
    eq (8) and its elimination. Returns the scale, negated when the points are not surely
    regular or the system is singular."""
    d = src.shape[1]
    for a in range(d):
        total = 0.0
        for i in range(k):
            total += src[i, a]
        centre[a] = total / k
    ss = 0.0
    for i in range(k):
        for a in range(d):
            v = src[i, a] - centre[a]
            ss += v * v
    s = math.sqrt(ss / k)
    if not s > 0:
        s = 1.0
    for i in range(k):
        for a in range(d):
            x[i, a] = (src[i, a] - centre[a]) / s
    # Surely regular: no near-duplicates, and the Gram matrix G = xᵀx well conditioned
    # (σ_min/σ_max >= sqrt(det G / tr(G)^d) in 2-D and 3-D).
    for i in range(k):
        for j in range(i):
            sq = 0.0
            for a in range(d):
                v = x[i, a] - x[j, a]
                sq += v * v
            if not sq > _REGULAR**2:
                return -s
    G = np.zeros((d, d))
    for i in range(k):
        for a in range(d):
            for e in range(d):
                G[a, e] += x[i, a] * x[i, e]
    if d == 2:
        det = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
        trace = G[0, 0] + G[1, 1]
    else:
        det = (
            G[0, 0] * (G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1])
            - G[0, 1] * (G[1, 0] * G[2, 2] - G[1, 2] * G[2, 0])
            + G[0, 2] * (G[1, 0] * G[2, 1] - G[1, 1] * G[2, 0])
        )
        trace = G[0, 0] + G[1, 1] + G[2, 2]
    if not det > _REGULAR**2 * trace**d:
        return -s
    # The system of eq (8) with λ in normalised units (``warp._solve_tps``).
    lam_n = lam / (s if linear else s**2)
    size = k + d + 1
    for i in range(size):
        for j in range(size):
            system[i, j] = 0.0
    for i in range(k):
        for j in range(k):
            sq = 0.0
            for a in range(d):
                v = x[i, a] - x[j, a]
                sq += v * v
            phi[i, j] = phi_of(sq, linear)
            system[i, j] = phi[i, j] + (lam_n if i == j else 0.0)
        system[i, k] = 1.0
        system[k, i] = 1.0
        for a in range(d):
            system[i, k + 1 + a] = x[i, a]
            system[k + 1 + a, i] = x[i, a]
    if not gauss_lu(system, size, piv, mult):
        return -s
    return s


@compiled(defer=True)
def gauss_lu(A, size, piv, mult):  # pragma: no cover - compiled
    """Gaussian elimination of A in place with partial pivoting, as LAPACK's gesv: the upper
    triangle stays in A, the row swaps in ``piv`` and the multipliers in ``mult`` (for
    ``gauss_solve``); False when a pivot is 0."""
    for col in range(size):
        p = col
        big = abs(A[col, col])
        for r in range(col + 1, size):
            if abs(A[r, col]) > big:
                big = abs(A[r, col])
                p = r
        if big == 0.0:
            return False
        piv[col] = p
        if p != col:
            for j in range(size):
                A[col, j], A[p, j] = A[p, j], A[col, j]
        inv = 1.0 / A[col, col]
        for r in range(col + 1, size):
            f = A[r, col] * inv
            mult[r, col] = f
            if f != 0.0:
                for j in range(col + 1, size):
                    A[r, j] -= f * A[col, j]
    return True


@compiled(defer=True)
def gauss_solve(A, B, size, piv, mult):  # pragma: no cover - compiled
    """Solve A X = B (X into B) after ``gauss_lu``: B's row swaps and eliminations in the order
    they were made on A, then back substitution; False when the solution is not finite."""
    cols = B.shape[1]
    for col in range(size):
        p = piv[col]
        if p != col:
            for j in range(cols):
                B[col, j], B[p, j] = B[p, j], B[col, j]
        for r in range(col + 1, size):
            f = mult[r, col]
            if f != 0.0:
                for j in range(cols):
                    B[r, j] -= f * B[col, j]
    for col in range(size - 1, -1, -1):
        for j in range(cols):
            v = B[col, j]
            for r in range(col + 1, size):
                v -= A[col, r] * B[r, j]
            B[col, j] = v / A[col, col]
            if not np.isfinite(B[col, j]):
                return False
    return True


@compiled(defer=True)
def blend_weights(path, p, mk, rate, width, out):  # pragma: no cover - compiled
    """The template's part of the ``"blend"`` correction (``displacement.blend_correction``) of
    marker ``mk``'s first p steps (``path`` (P, m, d)): the start's share k(u) and the blend
    weight w of each step into ``out`` (2, P)."""
    d = path.shape[2]
    total = 0.0
    for step in range(1, p):
        sq = 0.0
        for a in range(d):
            v = path[step, mk, a] - path[step - 1, mk, a]
            sq += v * v
        total += math.sqrt(sq)
    seg_sq = 0.0
    for a in range(d):
        v = path[p - 1, mk, a] - path[0, mk, a]
        seg_sq += v * v
    run = 0.0
    for step in range(p):
        if step:
            sq = 0.0
            for a in range(d):
                v = path[step, mk, a] - path[step - 1, mk, a]
                sq += v * v
            run += math.sqrt(sq)
        if total > 0:
            u = run / total
        elif p > 1:
            u = step / (p - 1)
        else:
            u = 0.0
        out[0, step] = (1.0 + rate * u) * math.exp(-rate * u)
        along = 0.0
        for a in range(d):
            along += (path[step, mk, a] - path[0, mk, a]) * (path[p - 1, mk, a] - path[0, mk, a])
        t = min(max(along / (seg_sq if seg_sq > 0 else 1.0), 0.0), 1.0)
        r_sq = 0.0
        for a in range(d):
            v = path[step, mk, a] - path[0, mk, a] - t * (path[p - 1, mk, a] - path[0, mk, a])
            r_sq += v * v
        out[1, step] = math.exp(-r_sq / (width * width * seg_sq)) if seg_sq > 0 else 0.0


@compiled(defer=True)
def blend_apply(path, mapped, out, p, mk, weights):  # pragma: no cover - compiled
    """The ``"blend"`` correction of marker ``mk``'s first p steps from ``blend_weights``:
    written to ``out[:p, mk]`` and added to ``mapped[:p, mk]`` (``path``, ``mapped`` (P, m, d))."""
    d = path.shape[2]
    for step in range(p):
        kk, w = weights[0, step], weights[1, step]
        for a in range(d):
            start = mapped[0, mk, a] - path[0, mk, a]
            goal = mapped[p - 1, mk, a] - path[p - 1, mk, a]
            here = mapped[step, mk, a] - path[step, mk, a]
            out[step, mk, a] = (1.0 - w) * (goal + (start - goal) * kk - here)
    for step in range(p):  # added once all are known: the ends' displacements are inputs
        for a in range(d):
            mapped[step, mk, a] += out[step, mk, a]


@compiled(defer=True)
def warp_steps(  # pragma: no cover - compiled
    path, p, mk, centre, s, x, control, weights, affine, k, linear, out, phis, fresh
):  # fmt: skip
    """f(x) = a0 + A x + Σ ω_i φ(|x - c_i|) of marker ``mk``'s first p points of ``path``
    (P, m, d), each normalised (x - ``centre``) / ``s`` into the scratch ``x`` (d,), into
    ``out[:p, mk]``; the φ values are computed into ``phis[step, mk]`` when ``fresh``, else read
    from there. One call per marker: array arguments cost reference counting per call, more
    than a point's arithmetic, so the loop over the points is inside."""
    d = x.shape[0]
    for step in range(p):
        for a in range(d):
            x[a] = (path[step, mk, a] - centre[a]) / s
        for a in range(d):
            lin = 0.0
            for e in range(d):
                lin += x[e] * affine[1 + e, a]
            out[step, mk, a] = affine[0, a] + lin
        bend0 = bend1 = bend2 = 0.0
        for i in range(k):
            if fresh:
                sq = 0.0
                for e in range(d):
                    v = control[i, e] - x[e]
                    sq += v * v
                f = phi_of(sq, linear)
                phis[step, mk, i] = f
            else:
                f = phis[step, mk, i]
            bend0 += weights[i, 0] * f
            bend1 += weights[i, 1] * f
            if d == 3:
                bend2 += weights[i, 2] * f
        out[step, mk, 0] += bend0
        out[step, mk, 1] += bend1
        if d == 3:
            out[step, mk, 2] += bend2


@compiled(defer=True)
def cloud_steps(
    mapped, p, mk, grid, room, half, base, valid, counts, where, sq
):  # pragma: no cover
    """The clouds of ``mapped[:p, mk]`` (``cloud.candidate_cloud``), one call per marker (array
    arguments cost reference counting per call): each point's nearest grid point into
    ``base[step]`` (d,), the box cells within the radius into ``valid[step]`` (c,), their
    number into ``counts[step]`` and their offsets in Fortran order into ``where[step]``
    (d, c); ``sq`` (d + 1, S) is scratch. False (at once) when a point is not finite or too
    large for the grid.

    A cell is inside when (room - a) - b >= c (2-D: room - a >= b) for the squared distances
    a, b, c along the axes, or when it is the nearest grid point. Along the first axis,
    room - a rises to its peak at the middle offset and falls after it (the nearest grid
    point is at most half a step away; squaring and subtracting are monotone in floating
    point), so each line's cells inside are one run around the middle, found by walking out
    from it; a line whose middle cell is not inside (nor the nearest point) is empty.
    ``valid`` comes zeroed."""
    d = mapped.shape[2]
    S = 2 * half + 1
    for t in range(S):
        sq[d, t] = t - half  # the offsets, as floats
    for step in range(p):
        for a in range(d):
            q = mapped[step, mk, a] / grid
            if not abs(q) <= _HUGE:
                return False
            r = np.rint(q)
            base[step, a] = np.int64(r)
            frac = q - r
            for t in range(S):
                v = (t - half) - frac
                sq[a, t] = v * v
        for t in range(S):  # the room left by the first axis: room - a, as the rule has it
            sq[0, t] = room - sq[0, t]
        peak = sq[0, half]
        w = 0
        if d == 2:
            for t1 in range(S):
                s1 = sq[1, t1]
                if s1 > peak and t1 != half:
                    continue
                lo = hi = half
                while lo > 0 and s1 <= sq[0, lo - 1]:
                    lo -= 1
                while hi < S - 1 and s1 <= sq[0, hi + 1]:
                    hi += 1
                o1 = sq[d, t1]
                for t0 in range(lo, hi + 1):
                    valid[step, t0 * S + t1] = True
                    where[step, 0, w] = sq[d, t0]
                    where[step, 1, w] = o1
                    w += 1
        else:
            fewest = sq[1, 0]  # the smallest second-axis square
            for t in range(S):
                fewest = min(fewest, sq[1, t])
            for t2 in range(S):
                s2 = sq[2, t2]  # a plane is skipped when (room - a) - b <= peak - fewest < c
                if s2 > peak - fewest and t2 != half:
                    continue
                o2 = sq[d, t2]
                for t1 in range(S):
                    s1 = sq[1, t1]
                    if s2 > peak - s1 and not (t1 == half and t2 == half):
                        continue
                    lo = hi = half
                    while lo > 0 and s2 <= sq[0, lo - 1] - s1:
                        lo -= 1
                    while hi < S - 1 and s2 <= sq[0, hi + 1] - s1:
                        hi += 1
                    o1 = sq[d, t1]
                    line = t1 * S + t2
                    for t0 in range(lo, hi + 1):
                        valid[step, t0 * S * S + line] = True
                        where[step, 0, w] = sq[d, t0]
                        where[step, 1, w] = o1
                        where[step, 2, w] = o2
                        w += 1
        counts[step] = w
    return True


@compiled(defer=True)
def taut_kernel(lo, hi, start, lengths):  # pragma: no cover - compiled
    """(N, p, d) taut strings through the boxes ``lo``/``hi`` (N, p, d) from ``start`` (N, d):
    ``route.taut``'s kernel, one route and axis at a time (``taut_axis``); steps past
    ``lengths`` (N,) repeat the last real point."""
    N, p, d = lo.shape
    out = np.empty((N, p, d))
    for n in range(N):
        q = min(lengths[n], p)
        for a in range(d):
            taut_axis(lo[n, :, a], hi[n, :, a], start[n, a], q, out[n, :, a])
        for step in range(q, p):
            for a in range(d):  # element by element (see assemble_row)
                out[n, step, a] = out[n, q - 1, a]
    return out


@compiled(defer=True)
def taut_route(track, mapped, mk, length, grid, out, lo, hi, line):  # pragma: no cover
    """``route.taut`` of one route ``track`` (P, d) of marker ``mk`` into ``out[:, mk]``
    (``out`` (P, m, d)), its last real point held at the point of its cell nearest the warped
    end ``mapped[length - 1, mk]``; ``lo``, ``hi``, ``line`` (P,) are scratch."""
    P, d = track.shape
    q = min(length, P)
    for a in range(d):
        for step in range(P):
            lo[step] = track[step, a] - 0.5 * grid
            hi[step] = track[step, a] + 0.5 * grid
        end = min(max(mapped[q - 1, mk, a], lo[q - 1]), hi[q - 1])  # np.clip
        lo[q - 1] = end
        hi[q - 1] = end
        taut_axis(lo, hi, track[0, a], q, line)
        for step in range(q):
            out[step, mk, a] = line[step]
        for step in range(q, P):
            out[step, mk, a] = line[q - 1]


@compiled(defer=True)
def taut_axis(lo, hi, x0, q, out):  # pragma: no cover - compiled
    """min Σ (x_{l+1} - x_l)² over x_0..x_{q-1} with x_0 = ``x0`` and lo_l <= x_l <= hi_l
    (l >= 1), into ``out``: the shortest path through the boxes in the (l, x) plane (the taut
    string, which minimises every convex sum of the steps at once). From the last bend (a, x_a)
    it keeps the steepest lower and the flattest upper slope seen; when a box leaves that window
    the string bends at the box corner that set the slope it crossed. The end is free: the last
    piece is flat where the window allows, else it bends at the corner of the nearer slope."""
    out[0] = x0
    a, xa = 0, x0
    while a < q - 1:
        low, high = -np.inf, np.inf
        at_low, at_high = a, a
        bend, slope, corner = -1, 0.0, 0.0
        for t in range(a + 1, q):
            s_lo = (lo[t] - xa) / (t - a)
            s_hi = (hi[t] - xa) / (t - a)
            if s_lo > high:
                bend, slope, corner = at_high, high, hi[at_high]
                break
            if s_hi < low:
                bend, slope, corner = at_low, low, lo[at_low]
                break
            if s_lo > low:
                low, at_low = s_lo, t
            if s_hi < high:
                high, at_high = s_hi, t
        if bend < 0:  # the free end
            if low <= 0.0 <= high:
                for t in range(a + 1, q):
                    out[t] = xa
                return
            if low > 0.0:
                bend, slope, corner = at_low, low, lo[at_low]
            else:
                bend, slope, corner = at_high, high, hi[at_high]
        for t in range(a + 1, bend):
            out[t] = xa + slope * (t - a)
        out[bend] = corner
        a, xa = bend, corner


@compiled(defer=True)
def dtw_means(mean, path, band, out):  # pragma: no cover - compiled
    """Dynamic time warping of ``path`` (T, D) onto ``mean`` (S, D), into ``out`` (S, D): for each
    step of ``mean`` the average of the ``path`` points the warping matches to it.

    The warping minimises the summed squared distances of its matched pairs, from (0, 0) to
    (S-1, T-1) by steps (1, 0), (0, 1), (1, 1), within ``band`` steps of the diagonal l·T/S
    (Sakoe-Chiba); ties prefer the diagonal, then the ``mean``'s step."""
    S, T, D = mean.shape[0], path.shape[0], mean.shape[1]
    cost = np.full((S + 1, T + 1), np.inf)
    cost[0, 0] = 0.0
    for i in range(1, S + 1):
        centre = i * T / S
        lo = max(1, int(centre - band))
        hi = min(T, int(centre + band) + 1)
        for j in range(lo, hi + 1):
            total = 0.0
            for a in range(D):
                gap = mean[i - 1, a] - path[j - 1, a]
                total += gap * gap
            cost[i, j] = total + min(cost[i - 1, j - 1], cost[i - 1, j], cost[i, j - 1])
    count = np.zeros(S)
    for step in range(S):
        for a in range(D):
            out[step, a] = 0.0
    i, j = S, T
    while i > 0 and j > 0:
        count[i - 1] += 1.0
        for a in range(D):
            out[i - 1, a] += path[j - 1, a]
        diagonal, up, left = cost[i - 1, j - 1], cost[i - 1, j], cost[i, j - 1]
        if diagonal <= up and diagonal <= left:
            i -= 1
            j -= 1
        elif up <= left:
            i -= 1
        else:
            j -= 1
    for step in range(S):
        for a in range(D):
            out[step, a] /= count[step]


@cache
def python_twin() -> types.SimpleNamespace:
    """This module's kernels as plain Python functions calling each other (slow, same bits)."""
    return twins(globals())


def _warm_up() -> None:
    """Compile (or load from numba's cache) every kernel on a tiny problem."""
    offsets = np.array([[a, b] for a in (-1, 0, 1) for b in (-1, 0, 1)], np.int64)
    offsets.flags.writeable = False  # as cloud.box_offsets hands them out
    order = np.array([0, 3, 6, 1, 4, 7, 2, 5, 8], np.int64)  # Fortran order of the 3 × 3 box
    base = np.zeros((1, 3, 2), np.int64)
    start = np.zeros((1, 2))
    lengths = np.full(1, 3, np.int64)
    first = first_costs(base, start, 1.0, offsets)
    _, cells = dp_kernel(first, base, np.ones((1, 3, 9), bool), offsets, order, lengths)
    path = assemble(base, cells, offsets, 1.0, start, lengths)
    taut_kernel(path - 0.5, path + 0.5, start, lengths)
    dtw_means(path[0], path[0][::-1].copy(), 1.0, np.empty((3, 2)))
    src = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]])
    one = np.ones(1, np.int64)
    out = (np.zeros((1, 25)), np.zeros((4, 1, 2, 1, 2)), np.zeros((1, 1, 2, 2), np.int64),
           np.zeros((1, 1, 2, 9), bool))  # fmt: skip
    plan_kernel(*out, 0, 1, np.zeros((1, 2, 1, 2)), 0 * one, 2 * one, src, src + 1, 3 * one,
                np.zeros((0, 2, 1, 2)), -one, np.full((1, 1, 2), np.nan), 0.0, False, 1.0, 1.0,
                1.0, offsets, order, one, 6.0, 1.0, -one, True)  # fmt: skip


on_warm_up(_warm_up)
