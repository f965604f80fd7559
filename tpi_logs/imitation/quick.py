"""The quick paths of ``imitate`` and ``imitate_batch``: plans without constraints on the
compiled core, checking only what it needs.

Anything they do not plan (a bad argument, a degenerate warp, a value the core leaves to numpy)
comes back as None and goes to the general planner (``batch.plan_batch``), which plans it or
refuses it with its own errors; items of a batch the core leaves are planned by the numpy path.
"""

from __future__ import annotations

import math
from functools import cache, partial

import numpy as np

from tpi_logs.choices import (
    ADJUSTS,
    KERNELS,
    REFINES,
)
from tpi_logs.compiled import numpy_only, ready
from tpi_logs.errors import InvalidArgumentError
from tpi_logs.imitation import batch, fast
from tpi_logs.imitation.cloud import box_half, check_cloud
from tpi_logs.imitation.displacement import rigid_beyond_start, rigid_beyond_start_batch
from tpi_logs.imitation.result import Plan, Solved

QUICK_DISPLACEMENTS = ("warp", "blend", "auto")  # "scaled" corrections are made in numpy (batch)
_MINUS_ONE, _ZERO, _ONE = (np.full(1, v, np.int64) for v in (-1, 0, 1))


def quick_plan(
    path, source, target, start, lam, kernel, displacement, adjust, radius, grid, route,
    refine, max_iterations, marker,
) -> Plan | None:  # fmt: skip
    """``imitate`` of one plan without constraints on the compiled core, checking only what it
    needs; None for anything else (a bad argument, a degenerate warp, a value the core leaves to
    numpy), which ``imitate_batch`` then plans or refuses with its own errors."""
    if not quick_options(lam, kernel, displacement, adjust, route, refine, max_iterations):
        return None
    path = np.asarray(path, dtype=float)
    single = path.ndim == 2
    path3 = path[:, None] if single else path
    if path3.ndim != 3 or path3.shape[2] not in (2, 3) or not len(path3):
        return None
    p, m, d = path3.shape
    src, dst = np.asarray(source, dtype=float), np.asarray(target, dtype=float)
    if src.ndim != 2 or src.shape != dst.shape or src.shape[1] != d or not len(src):
        return None
    if start is None:
        starts = _no_starts(m, d)
    else:
        starts = np.array(np.broadcast_to(np.asarray(start, dtype=float), (m, d)))[None]
        nan = np.isnan(starts)
        if np.isinf(starts).any() or (nan.any(-1) != nan.all(-1)).any():
            return None
    if not -m <= marker < m:
        return None
    if displacement == "auto" and rigid_beyond_start(path3, src, dst):
        # the size law ("scaled") is made in numpy, on the general path, decided here once
        return batch.plan_batch(
            [path], [src], [dst], starts=[start], lam=lam, kernel=kernel,
            displacement="scaled", adjust=adjust, radius=radius, grid=grid, route=route,
            refine=refine, max_iterations=max_iterations, marker=marker,
        )[0]  # fmt: skip
    try:
        check_cloud(radius, grid, d)
    except InvalidArgumentError:
        return None
    relaxations = m * p * ((2 * box_half(radius, grid) + 1) ** d) ** 2
    out = fast.solve(
        path3[None],
        np.array([p], np.int64),
        src[None],
        dst[None],
        np.array([len(src)], np.int64),
        batch.NO_SHIFTS[d - 2],
        _MINUS_ONE,
        starts,
        lam,
        kernel == "linear",
        radius,
        grid,
        blend_of=_ONE if displacement != "warp" else _ZERO,
        template_of=_MINUS_ONE,
        taut=refine == "taut",
        compiled=ready(wait=relaxations > batch.TWIN_WORK),
    )
    reals = out.reals[0]
    if not reals[-1] > 0.5:  # left to the numpy path
        return None
    routed, mapped, cost = out.tracks[1, 0], out.tracks[0, 0], reals[-1 - 2 * m : -1 - m]
    lattice = routed
    if refine == "taut":  # the kernel's _taut_padded
        routed, cost = out.tracks[3, 0], reals[-1 - m : -1]
    if single:
        routed, mapped, cost, lattice = routed[:, 0], mapped[:, 0], cost[0], lattice[:, 0]
    solved = Solved(
        out.base, out.valid, grid, radius, partial(batch.warps_of, out, kernel), batch.CLEAN
    )
    return Plan(
        path=routed,
        mapped=mapped,
        control_source=src,
        control_target=dst,
        cost=cost,
        ipa_iterations=0,
        converged=True,
        waypoints_met=batch.NONE,
        obstacles_clear=batch.NONE,
        warnings=(),
        routes=(routed.copy(),),
        lattice=lattice,
        _solved=solved,
        _index=0,
    )


def quick_options(lam, kernel, displacement, adjust, route, refine, max_iterations) -> bool:
    """Whether the options are valid ones the compiled core plans without IPA."""
    return (
        batch.FAST
        and not numpy_only()
        and route == "dp"
        and refine in REFINES
        and kernel in KERNELS
        and displacement in QUICK_DISPLACEMENTS
        and adjust in ADJUSTS
        and type(max_iterations) is int
        and max_iterations >= 0
        and isinstance(lam, int | float)
        and math.isfinite(lam)
        and lam >= 0
    )


def quick_batch(paths, sources, targets, options: dict) -> list[Plan] | None:
    """``imitate_batch`` without constraints or starts on the compiled core, its checks and
    padding done on whole arrays; None for anything else (bad arguments or values, which the
    general path refuses with its own errors). Items the core leaves (degenerate warps) are
    planned by the numpy path. ``options``: ``imitate_batch``'s keywords but the constraints."""
    lam, kernel, displacement, adjust, radius, grid, route, refine, max_iterations, marker = (
        options[name]
        for name in (
            "lam", "kernel", "displacement", "adjust", "radius", "grid", "route", "refine",
            "max_iterations", "marker",
        )
    )  # fmt: skip
    B = len(paths)
    if not (B and len(sources) == B and len(targets) == B):
        return None
    if not quick_options(lam, kernel, displacement, adjust, route, refine, max_iterations):
        return None
    # Each distinct input object is converted, checked and padded once (a study's row passes
    # one template's arrays for all its tasks), then gathered per item.
    path_u, path_of = _distinct(paths)
    src_u, src_of = _distinct(sources)
    dst_u, dst_of = _distinct(targets)
    try:
        arrays = [np.asarray(x, dtype=float) for x in path_u]
        srcs_u = [np.asarray(x, dtype=float) for x in src_u]
        dsts_u = [np.asarray(x, dtype=float) for x in dst_u]
    except (TypeError, ValueError):
        return None
    lead = arrays[0].shape[1:]  # (d,) or (m, d)
    single = len(lead) == 1
    if not (1 <= len(lead) <= 2 and lead[-1] in (2, 3)):
        return None
    m, d = (1, lead[0]) if single else lead
    if not all(a.shape[1:] == lead for a in arrays):
        return None
    if not all(s.ndim == 2 and s.shape[1] == d for s in (*srcs_u, *dsts_u)):
        return None
    lengths_u = np.fromiter(map(len, arrays), np.int64, len(arrays))
    counts_u = np.fromiter(map(len, srcs_u), np.int64, len(srcs_u))
    dst_counts_u = np.fromiter(map(len, dsts_u), np.int64, len(dsts_u))
    lengths, counts = lengths_u[path_of], counts_u[src_of]
    if not np.array_equal(counts, dst_counts_u[dst_of]):
        return None
    if lengths.min() == 0 or counts.min() == 0 or not -m <= marker < m:
        return None
    try:
        check_cloud(radius, grid, d)
    except InvalidArgumentError:
        return None
    flat = np.concatenate(arrays).reshape(-1, m, d)
    src_flat, dst_flat = np.concatenate(srcs_u), np.concatenate(dsts_u)
    if not (
        np.isfinite(flat).all() and np.isfinite(src_flat).all() and np.isfinite(dst_flat).all()
    ):
        return None
    P, K = int(lengths.max()), int(counts.max())
    padded = _pad_rows(flat, lengths_u, P)  # (distinct paths, P, m, d), item b's: path_of[b]
    src = _pad_rows(src_flat, counts_u, K, 0.0)[src_of]  # (B, K, d), rows past a count 0
    dst = _pad_rows(dst_flat, dst_counts_u, K, 0.0)[dst_of]
    first = padded[path_of, 0]  # (B, m, d): each item's first path point per marker
    if displacement == "auto" and rigid_beyond_start_batch(first, src, dst, counts).any():
        return None  # the size law ("scaled") is made in numpy, on the general path
    relaxations = int(lengths.sum()) * m * ((2 * box_half(radius, grid) + 1) ** d) ** 2
    # Items given the same template path and control point arrays (a study's row) share the
    # kernel's template work: numbered by the pair of distinct inputs, alive for this call.
    template_of = path_of * len(src_u) + src_of
    plans: list = [None] * B
    late: dict = {}  # what is read only once the kernel is done

    def build(out: fast.Solution) -> None:
        """Every item's Plan from views of ``out``, made while the kernel may still be planning
        (``fast.solve``'s ``meanwhile``): nothing of ``out`` is read here."""
        solved = Solved(
            out.base, out.valid, grid, radius, partial(batch.warps_of, out, kernel), batch.CLEAN * B
        )
        mapped_all, routed_all = out.tracks[0], out.tracks[1]
        costs = out.reals[:, -1 - 2 * m : -1 - m]
        lattice_all = routed_all
        if refine == "taut":  # the kernel's _taut_padded
            routed_all, costs = out.tracks[3], out.reals[:, -1 - m : -1]
        tracks = lattice_all, routed_all, mapped_all
        if single:  # each cost a scalar, read once the kernel is done
            tracks, costs = tuple(a[:, :, 0] for a in tracks), costs[:, 0]
        lattice_all, routed_all, mapped_all = tracks
        routes_all = np.empty_like(routed_all)  # each plan's routes[0]: a copy of its path
        late.update(costs=costs, routes=routes_all, routed=routed_all)
        for b, p in enumerate(lengths.tolist()):
            plans[b] = Plan(
                routed_all[b, :p], mapped_all[b, :p], srcs_u[src_of[b]], dsts_u[dst_of[b]],
                None if single else costs[b], 0, True, batch.NONE, batch.NONE, (),
                (routes_all[b, :p],), lattice_all[b, :p], solved, b,
            )  # fmt: skip

    out = fast.solve(
        padded,
        lengths,
        src,
        dst,
        counts,
        batch.NO_SHIFTS[d - 2],
        np.full(B, -1, np.int64),
        np.full((B, m, d), np.nan),
        lam,
        kernel == "linear",
        radius,
        grid,
        blend_of=np.full(B, displacement != "warp", np.int64),
        path_of=path_of,
        template_of=template_of,
        taut=refine == "taut",
        compiled=ready(wait=relaxations > batch.TWIN_WORK),
        meanwhile=build,
    )
    ok = out.reals[:, -1] > 0.5
    np.copyto(late["routes"], late["routed"])
    if single:
        for plan, cost in zip(plans, late["costs"], strict=True):
            plan.cost = cost
    if not ok.all():
        rest = np.flatnonzero(~ok).tolist()
        again = batch.plan_batch(
            [paths[i] for i in rest],
            [sources[i] for i in rest],
            [targets[i] for i in rest],
            **options,
            core=False,  # the compiled core just left them
        )
        for i, plan in zip(rest, again, strict=True):
            plans[i] = plan
    return plans


def _distinct(items) -> tuple[list, np.ndarray]:
    """The distinct objects of ``items`` (by identity, in order of first appearance) and the
    index among them of each item (int64)."""
    ids = np.fromiter(map(id, items), np.uintp, len(items))  # one object per id while items lives
    _, first, inverse = np.unique(ids, return_index=True, return_inverse=True)
    order = np.argsort(first)  # the distinct ids in order of first appearance
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    return [items[i] for i in first[order].tolist()], rank[inverse.ravel()]


def _pad_rows(flat: np.ndarray, lengths: np.ndarray, width: int, fill: float | None = None):
    """(n, width, ...) from the concatenated rows ``flat`` of n runs of ``lengths`` rows: each
    run padded by repeating its last row, or with ``fill``."""
    begin = np.cumsum(lengths) - lengths
    rows = np.arange(width)
    padded = flat[np.minimum(rows, lengths[:, None] - 1) + begin[:, None]]
    if fill is not None:
        padded[rows >= lengths[:, None]] = fill
    return padded


@cache
def _no_starts(m: int, d: int) -> np.ndarray:
    """(1, m, d) NaN: every marker starts at its warped first point (shared; the kernel only
    reads it, and a read-only array would be another compiled specialisation)."""
    return np.full((1, m, d), np.nan)
