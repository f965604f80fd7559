"""The compiled planner core: warp fit, warp, candidate cloud and route of a batch in one kernel.

``solve`` does for a padded batch what ``warp.fit_warps``, ``WarpBatch.apply``,
``cloud.candidate_cloud`` and ``route.route`` (method ``"dp"``) do one numpy call at a time,
with the same formulas in the same order: the routes are the same and the warped paths agree to
rounding. It handles regular warps only: an item whose template control points are duplicates
or affinely dependent, or nearly so (a normalised pair distance below 1e-6, or a lower bound on
the smallest singular value relative to the largest below 1e-6: far above the 1e-9 at which
``fit_warps`` switches to its fallbacks), or whose warped path is not finite or too large for
the grid, is flagged, and the caller plans it on the numpy path, which gives the documented
fallbacks and errors.
"""

from __future__ import annotations

import numpy as np

from tpi_logs.compiled import compiled, on_warm_up
from tpi_logs.imitation.cloud import box_half, box_offsets
from tpi_logs.imitation.route import _fortran, assemble_row, dp_row, dp_work, first_row

_REGULAR = 1e-6  # relative pair distance and singular value bound that are surely regular
_HUGE = 2.0**52  # grid coordinates beyond this are refused by candidate_cloud
FIELDS = (
    "centre",
    "scale",
    "control",
    "weights",
    "affine",
    "energy",
    "mapped",
    "base",
    "valid",
    "path",
    "cost",
    "ok",
)


def solve(
    paths: np.ndarray,
    lengths: np.ndarray,
    sources: np.ndarray,
    targets: np.ndarray,
    counts: np.ndarray,
    shifts: np.ndarray,
    shift_of: np.ndarray,
    starts: np.ndarray,
    lam: float,
    linear: bool,
    radius: float,
    grid: float,
) -> dict[str, np.ndarray]:
    """Plan a padded batch with the ``"dp"`` route.

    Parameters
    ----------
    paths : ndarray, shape (n, P, m, d)
        Template paths, padded past ``lengths`` (n,) (int64) with anything finite.
    sources, targets : ndarray, shape (n, K, d)
        Control points; the first ``counts[b]`` (int64) rows are item b's, the rest 0.
    shifts : ndarray, shape (s, P, d)
        Spread shifts, added to item b's warped path when ``shift_of[b]`` (int64) >= 0.
    starts : ndarray, shape (n, m, d)
        Route starts; rows with a NaN take the warped first point.
    lam, linear, radius, grid
        λ >= 0, the -r kernel (else r² log r), cloud radius and grid (checked by the caller).

    Returns
    -------
    dict of ndarray, keys ``FIELDS``
        The warps (``centre`` (n, d), ``scale`` (n,), ``control``/``weights`` (n, K, d),
        ``affine`` (n, d+1, d), ``energy`` (n,)), the warped paths ``mapped`` (n, P, m, d), the
        clouds ``base`` (n, m, P, d) and ``valid`` (n, m, P, S**d), the routes ``path``
        (n, P, m, d) and ``cost`` (n, m), and ``ok`` (n,): False for the items left to the
        numpy path (their other entries are meaningless).
    """
    d = paths.shape[-1]
    half = box_half(radius, grid)
    out = plan_kernel(
        paths,
        lengths,
        sources,
        targets,
        counts,
        shifts,
        shift_of,
        starts,
        float(lam),
        bool(linear),
        (radius / grid) ** 2 * (1 + 1e-12),
        float(grid),
        grid**2,
        box_offsets(half, d),
        _fortran(half, d),
    )
    return dict(zip(FIELDS, out, strict=True))


@compiled
def plan_kernel(  # pragma: no cover - compiled
    paths, lengths, sources, targets, counts, shifts, shift_of, starts, lam, linear, room,
    grid, grid2, offsets, order,
):  # fmt: skip
    """``solve``'s kernel; ``room`` is the squared radius in grid steps (times 1 + 1e-12)."""
    n, P, m, d = paths.shape
    K = sources.shape[1]
    c = offsets.shape[0]
    centre = np.zeros((n, d))
    scale = np.ones(n)
    control = np.zeros((n, K, d))
    weights = np.zeros((n, K, d))
    affine = np.zeros((n, d + 1, d))
    energy = np.zeros(n)
    ok = np.zeros(n, np.bool_)
    mapped = np.zeros((n, P, m, d))
    base = np.zeros((n, m, P, d), np.int64)
    valid = np.zeros((n, m, P, c), np.bool_)
    routed = np.zeros((n, P, m, d))
    cost = np.zeros((n, m))
    work = dp_work(P, c, d)
    names, valid_counts = work[0], work[1]
    first = np.empty(c)
    chosen = np.empty(max(P - 1, 1), np.int64)
    track = np.empty((P, d))
    start = np.empty(d)
    system = np.empty((K + d + 1, K + d + 1))
    rhs = np.empty((K + d + 1, d))
    phi = np.empty((K, K))
    x = np.empty(d)
    half = -offsets[0, 0]
    sq = np.empty((d, 2 * half + 1))
    for b in range(n):
        k = counts[b]
        s, e, fitted = fit_one(
            sources[b], targets[b], k, lam, linear, centre[b], control[b], weights[b],
            affine[b], system, rhs, phi,
        )  # fmt: skip
        if not fitted:
            continue
        scale[b], energy[b] = s, e
        p = min(lengths[b], P)
        good = True
        control_b, weights_b, affine_b, mapped_b = control[b], weights[b], affine[b], mapped[b]
        for mk in range(m):
            base_r, valid_r = base[b, mk], valid[b, mk]
            for step in range(p):
                for a in range(d):
                    x[a] = (paths[b, step, mk, a] - centre[b, a]) / s
                warp_point(x, control_b, weights_b, affine_b, k, linear, mapped_b, step, mk)
                if shift_of[b] >= 0:
                    for a in range(d):
                        mapped_b[step, mk, a] += shifts[shift_of[b], step, a]
                good &= cloud_cell(
                    mapped_b, step, mk, grid, room, half, base_r, valid_r, names, valid_counts, sq
                )
            if not good:
                break
            for step in range(p, P):  # padded steps repeat the last real one
                mapped[b, step, mk] = mapped[b, p - 1, mk]
                base[b, mk, step] = base[b, mk, p - 1]
                valid[b, mk, step] = valid[b, mk, p - 1]
            known = True
            for a in range(d):
                known &= not np.isnan(starts[b, mk, a])
            for a in range(d):
                start[a] = starts[b, mk, a] if known else mapped[b, 0, mk, a]
            if P == 1:
                routed[b, 0, mk] = start
                continue
            first_row(base[b, mk, 1], start, grid, offsets, first)
            total = dp_row(first, base[b, mk], offsets, lengths[b], chosen, work)
            cost[b, mk] = total * grid2
            assemble_row(base[b, mk], chosen, offsets, grid, start, lengths[b], track)
            routed[b, :, mk] = track
        if not good:
            continue
        ok[b] = True
    return centre, scale, control, weights, affine, energy, mapped, base, valid, routed, cost, ok


@compiled(inline="always")
def phi_of(sq, linear):  # pragma: no cover - compiled
    """The kernel φ from a squared distance: r² log r = ½ r² log r², or -r (``warp._kernel``)."""
    if linear:
        return -np.sqrt(sq)
    return np.log(sq + 1e-300) * sq * 0.5


@compiled
def fit_one(src, dst, k, lam, linear, centre, x, w, aff, system, rhs, phi):  # pragma: no cover
    """Fit one regular warp (``warp.fit_warps``): writes ``centre`` (d,), the normalised points
    ``x`` (k, d), ``w`` (k, d) and ``aff`` (d+1, d); returns (scale, bending energy, fitted),
    fitted False when the points are not surely regular or the system is singular."""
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
    s = np.sqrt(ss / k)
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
                return s, 0.0, False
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
        return s, 0.0, False
    # The system of eq (8) with λ in normalised units (``warp._solve_tps``).
    lam_n = lam / (s if linear else s**2)
    size = k + d + 1
    for i in range(size):
        for j in range(size):
            system[i, j] = 0.0
        for a in range(d):
            rhs[i, a] = 0.0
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
            rhs[i, a] = dst[i, a]
    if not gauss(system, rhs, size):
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


@compiled
def gauss(A, B, size):  # pragma: no cover - compiled
    """Solve A X = B in place (X into B) by Gaussian elimination with partial pivoting, as
    LAPACK's gesv; False when a pivot is 0 or the solution is not finite."""
    cols = B.shape[1]
    for col in range(size):
        piv = col
        big = abs(A[col, col])
        for r in range(col + 1, size):
            if abs(A[r, col]) > big:
                big = abs(A[r, col])
                piv = r
        if big == 0.0:
            return False
        if piv != col:
            for j in range(size):
                A[col, j], A[piv, j] = A[piv, j], A[col, j]
            for j in range(cols):
                B[col, j], B[piv, j] = B[piv, j], B[col, j]
        inv = 1.0 / A[col, col]
        for r in range(col + 1, size):
            f = A[r, col] * inv
            if f != 0.0:
                for j in range(col + 1, size):
                    A[r, j] -= f * A[col, j]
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


@compiled(inline="always")
def warp_point(x, control, weights, affine, k, linear, out, step, mk):  # pragma: no cover
    """f(x) = a0 + A x + Σ ω_i φ(|x - c_i|) of one normalised point x (d,) into
    ``out[step, mk]`` (indices, not a view: a view per point costs more than its arithmetic)."""
    d = x.shape[0]
    for a in range(d):
        lin = 0.0
        for e in range(d):
            lin += x[e] * affine[1 + e, a]
        out[step, mk, a] = affine[0, a] + lin
    bend0 = bend1 = bend2 = 0.0
    for i in range(k):
        sq = 0.0
        for e in range(d):
            v = control[i, e] - x[e]
            sq += v * v
        f = phi_of(sq, linear)
        bend0 += weights[i, 0] * f
        bend1 += weights[i, 1] * f
        if d == 3:
            bend2 += weights[i, 2] * f
    out[step, mk, 0] += bend0
    out[step, mk, 1] += bend1
    if d == 3:
        out[step, mk, 2] += bend2


@compiled(inline="always")
def cloud_cell(
    mapped, step, mk, grid, room, half, base, valid, names, counts, sq
):  # pragma: no cover
    """The cloud of ``mapped[step, mk]`` (``cloud.candidate_cloud``): its nearest grid point into
    ``base[step]`` (d,), the box cells within the radius into ``valid[step]`` (c,), and those
    cells' C indices in Fortran order into ``names[step]``, their number into ``counts[step]``;
    ``sq`` (d, S) is scratch. False when the point is not finite or too large for the grid."""
    d = mapped.shape[2]
    S = 2 * half + 1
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
    # Cells are visited in Fortran order (the first axis fastest); a line of cells is skipped
    # when even its largest room is too small (room - a - b <= room - b <= room in floating
    # point, as a, b >= 0), so the cells tested are those of the exact rule. ``valid`` comes
    # zeroed.
    w = 0
    centre = (S**d) // 2  # the nearest grid point, always a candidate
    if d == 2:
        for t1 in range(S):
            if sq[1, t1] > room and t1 != half:
                continue
            for t0 in range(S):
                j = t0 * S + t1
                inside = (sq[1, t1] <= room - sq[0, t0]) | (j == centre)
                valid[step, j] = inside
                names[step, w] = j  # branch-free: kept when inside
                w += inside
    else:
        for t2 in range(S):
            if sq[2, t2] > room and t2 != half:
                continue
            for t1 in range(S):
                if sq[2, t2] > room - sq[1, t1] and not (t1 == half and t2 == half):
                    continue
                for t0 in range(S):
                    j = (t0 * S + t1) * S + t2
                    inside = (sq[2, t2] <= (room - sq[0, t0]) - sq[1, t1]) | (j == centre)
                    valid[step, j] = inside
                    names[step, w] = j
                    w += inside
    counts[step] = w
    return True


def _warm_up() -> None:
    """Compile (or load from numba's cache) ``plan_kernel`` on a tiny problem."""
    src = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]])
    path = np.zeros((1, 2, 1, 2))
    one = np.ones(1, np.int64)
    solve(path, 2 * one, src, src + 1, 3 * one, np.zeros((0, 2, 2)), -one,
          np.full((1, 1, 2), np.nan), 0.0, False, 1.0, 1.0)  # fmt: skip


on_warm_up(_warm_up)
