"""``imitate``: warp the template path into the task, route it through the clouds, adjust it.

Shapes: a template path is (p, d) for one tracked point or (p, m, d) for m markers (d = 2 image
pixels, d = 3 world metres); control points are (k, d), the template's P_i and the task's P_o
(paper, IV-A), conventionally with the start pair first. Every marker is warped by the same warp
and routed independently (the paper's "each point-of-interest independently"). The route of each
marker starts exactly at ``start`` (default: the warped first path point, which is the task start
when the start pair is among the control points and λ = 0; a marker whose ``start`` row is NaN,
e.g. one hidden at rest, takes that default). Waypoints and obstacles act on one
marker, ``marker`` (default -1, the hand).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cache, cached_property, partial

import numpy as np

from tpi_logs.choices import (
    ADJUSTS,
    DISPLACEMENTS,
    KERNELS,
    REFINES,
    ROUTES,
    Adjust,
    Displacement,
    Kernel,
    Refine,
    Route,
)
from tpi_logs.choices import check as check_choice
from tpi_logs.compiled import numpy_only, ready
from tpi_logs.errors import InvalidArgumentError
from tpi_logs.imitation import fast
from tpi_logs.imitation.adjust import (
    Check,
    Obstacle,
    Waypoint,
    as_constraints,
    check_constraints,
    spread_shift,
)
from tpi_logs.imitation.cloud import Cloud, box_half, candidate_cloud, check_cloud
from tpi_logs.imitation.route import route, taut
from tpi_logs.imitation.warp import Warp, WarpBatch, blend_correction, fit_warps

_FAST = True  # plan on the compiled core when it handles the options (tests turn it off)
_TWIN_WORK = 8e6  # DP cell pairs (steps × box²) up to which the Python twin plans meanwhile
_NO_SHIFTS = (np.zeros((0, 1, 1, 2)), np.zeros((0, 1, 1, 3)))  # no item has a shift
_NONE = np.zeros(0, bool)
_NONE.flags.writeable = False
_MINUS_ONE, _ZERO, _ONE = (np.full(1, v, np.int64) for v in (-1, 0, 1))
_CLEAN = ((),)  # the warnings of one regular warp


@dataclass
class _Solved:
    """The arrays of one solved batch, shared by its plans (so making a plan copies nothing)."""

    base: np.ndarray  # (n, m, P, d) cloud base
    valid: np.ndarray  # (n, m, P, S**d)
    grid: float
    radius: float
    make_warps: Callable[[], WarpBatch]  # the batch's warps, made when first asked for
    warnings: Sequence[tuple[str, ...]]  # (n,) each warp's warnings

    @cached_property
    def warps(self) -> WarpBatch:
        """The batch's warps (``WarpBatch``)."""
        return self.make_warps()


@dataclass
class Plan:
    """One imitated path and how it was made (units are the template path's: px or metres)."""

    path: np.ndarray  # routed path, the template path's shape (p, d) or (p, m, d)
    mapped: np.ndarray  # warped template path (plus the "blend" correction and the "spread"
    # IPA shift) before routing
    control_source: np.ndarray  # (k', d) template control points used, IPA pairs appended
    control_target: np.ndarray  # (k', d) their task positions
    cost: np.ndarray  # route energy (eq 9) per marker: () for (p, d) paths, (m,) otherwise
    ipa_iterations: int  # re-warps done by Iterative Plan Adjustment (0: none needed)
    converged: bool  # every waypoint met and every obstacle clear (True without constraints)
    waypoints_met: np.ndarray  # (w,) bool
    obstacles_clear: np.ndarray  # (o,) bool
    warnings: tuple[str, ...] = ()
    routes: tuple[np.ndarray, ...] = ()  # the routed path after 0, 1, … re-warps; last is path
    lattice: np.ndarray | None = None  # the final route's grid points, which ``refine="taut"``
    # moved within their cells to give path (the path itself with ``refine="lattice"``)
    _solved: _Solved | None = field(default=None, repr=False, compare=False)
    _index: int = field(default=0, repr=False, compare=False)

    @cached_property
    def warp(self) -> Warp:
        """The final warp (template → task)."""
        return self._solved.warps[self._index]

    @cached_property
    def cloud(self) -> Cloud:
        """Candidates per path point; ``cloud.base`` has the shape of ``path``."""
        solved, p = self._solved, len(self.path)
        base = solved.base[self._index, :, :p].swapaxes(0, 1)  # (p, m, d)
        valid = solved.valid[self._index, :, :p].swapaxes(0, 1)
        if self.path.ndim == 2:
            base, valid = base[:, 0], valid[:, 0]
        return Cloud(base, valid, solved.grid, solved.radius)

    @property
    def bending_energy(self) -> float:
        """Bending energy of the final warp (``Warp.bending_energy``)."""
        return float(self._solved.warps.bending_energy[self._index])


def imitate(
    template_path: np.ndarray,
    template_points: np.ndarray,
    task_points: np.ndarray,
    *,
    waypoints: Sequence[Waypoint] | np.ndarray | None = None,
    obstacles: Sequence[Obstacle] | np.ndarray | None = None,
    waypoint_tolerance: float | None = None,
    lam: float = 0.0,
    kernel: Kernel = "thin_plate_spline",
    displacement: Displacement = "blend",
    adjust: Adjust = "pair",
    radius: float = 2.0,
    grid: float = 1.0,
    route: Route = "dp",
    refine: Refine = "taut",
    max_iterations: int = 10,
    start: np.ndarray | None = None,
    marker: int = -1,
) -> Plan:
    """Plan the task path by imitating ``template_path`` (see the module docstring).

    Parameters
    ----------
    template_path : array_like, shape (p, d) or (p, m, d)
        The demonstrated path (d = 2 image pixels or d = 3 world units).
    template_points, task_points : array_like, shape (k, d)
        Control points P_i of the template and their positions P_o in the task.
    waypoints : sequence of Waypoint, or array_like of shape (n, d), optional
        Points the route of ``marker`` must pass; array rows share ``waypoint_tolerance``
        (default ``Waypoint.tolerance``).
    obstacles : sequence of Obstacle, or array_like of shape (n, d + 1), optional
        Discs/spheres to stay out of; array rows are centre and radius (margin 0).
    lam : float
        Thin-plate regulariser λ >= 0 (0 interpolates the control points).
    kernel : {"thin_plate_spline", "linear"}
        Radial kernel of the warp, r² log r or -r (``warp`` module).
    displacement : {"blend", "warp"}
        "blend" (default) keeps the warp near the template's start-goal segment and farther out
        blends the start's and goal's displacements along the path (``warp.blend_correction``,
        computed once from the task's own control points; IPA's control pairs and shifts act on
        top of it); "warp" moves every path point by the warp (the paper). Chosen by measurement
        (README, "Recorded demonstrations"): closer to the human on the recorded sets (worst
        ratio to DMP 3.01 → 1.05) and on the sample world's study (3-D mean MSD 14 965 → 9 374
        mm², left 5 313 → 5 300 px²).
    adjust : {"spread", "pair"}
        How Iterative Plan Adjustment fixes an unmet constraint (``adjust`` module): "pair" is
        the paper's step, a new control pair (that step's template point → the target) for the
        warp; "spread" adds to the warped path the smooth displacement ``spread_shift`` that
        takes the chosen route step onto its target.
    radius, grid : float
        Candidate cloud radius ρ and lattice step, in path units.
    route : {"dp", "single"}
        Exact dynamic programme or the paper's single-pass rule.
    refine : {"taut", "lattice"}
        "taut" (default) moves each of the route's grid points within its cell (±``grid``/2 per
        axis) to the taut string through those cells, the points that minimise the route
        energy there (``route.taut``): the same cells without the lattice's staircase, each
        marker's end at its cell's point nearest the goal, each step IPA fixed at its cell's
        point nearest the target. Constraints are checked on the reported path, ``cost`` is its
        energy and ``Plan.lattice`` keeps the grid points. "lattice" reports the grid points
        (the paper). Chosen by measurement (README, "Recorded demonstrations"): worst ratio to
        DMP on the recorded sets 1.05 → 1.00, to ProMP 1.08 → 1.02; sample world's 3-D mean
        MSD 9 374 → 8 958 mm² on the cells triangulated both ways.
    max_iterations : int
        Cap on IPA re-warps.
    start : array_like, shape (d,) or (m, d), optional
        Where each marker's route starts (default: its warped first point).
    marker : int
        The marker the constraints act on.

    Raises
    ------
    InvalidArgumentError
        A wrong shape, NaN or value, naming the argument.
    """
    if waypoints is None and obstacles is None and waypoint_tolerance is None:
        plan = _quick(
            template_path, template_points, task_points, start, lam, kernel, displacement,
            adjust, radius, grid, route, refine, max_iterations, marker,
        )  # fmt: skip
        if plan is not None:
            return plan
    return _imitate_batch(
        [template_path],
        [template_points],
        [task_points],
        waypoints=[waypoints],
        obstacles=[obstacles],
        starts=[start],
        waypoint_tolerance=waypoint_tolerance,
        lam=lam,
        kernel=kernel,
        displacement=displacement,
        adjust=adjust,
        radius=radius,
        grid=grid,
        route=route,
        refine=refine,
        max_iterations=max_iterations,
        marker=marker,
    )[0]


def _quick(
    path, source, target, start, lam, kernel, displacement, adjust, radius, grid, route,
    refine, max_iterations, marker,
) -> Plan | None:  # fmt: skip
    """``imitate`` of one plan without constraints on the compiled core, checking only what it
    needs; None for anything else (a bad argument, a degenerate warp, a value the core leaves to
    numpy), which ``imitate_batch`` then plans or refuses with its own errors."""
    if not _quick_options(lam, kernel, displacement, adjust, route, refine, max_iterations):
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
        _NO_SHIFTS[d - 2],
        _MINUS_ONE,
        starts,
        lam,
        kernel == "linear",
        radius,
        grid,
        blend_of=_ONE if displacement == "blend" else _ZERO,
        template_of=_MINUS_ONE,
        taut=refine == "taut",
        compiled=ready(wait=relaxations > _TWIN_WORK),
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
    solved = _Solved(out.base, out.valid, grid, radius, partial(_warps_of, out, kernel), _CLEAN)
    return Plan(
        path=routed,
        mapped=mapped,
        control_source=src,
        control_target=dst,
        cost=cost,
        ipa_iterations=0,
        converged=True,
        waypoints_met=_NONE,
        obstacles_clear=_NONE,
        warnings=(),
        routes=(routed.copy(),),
        lattice=lattice,
        _solved=solved,
        _index=0,
    )


def _quick_options(lam, kernel, displacement, adjust, route, refine, max_iterations) -> bool:
    """Whether the options are valid ones the compiled core plans without IPA."""
    return (
        _FAST
        and not numpy_only()
        and route == "dp"
        and refine in REFINES
        and kernel in KERNELS
        and displacement in DISPLACEMENTS
        and adjust in ADJUSTS
        and type(max_iterations) is int
        and max_iterations >= 0
        and isinstance(lam, int | float)
        and math.isfinite(lam)
        and lam >= 0
    )


def _quick_batch(paths, sources, targets, options: dict) -> list[Plan] | None:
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
    if not _quick_options(lam, kernel, displacement, adjust, route, refine, max_iterations):
        return None
    try:
        arrays = [np.asarray(x, dtype=float) for x in paths]
        srcs = [np.asarray(x, dtype=float) for x in sources]
        dsts = [np.asarray(x, dtype=float) for x in targets]
    except (TypeError, ValueError):
        return None
    lead = arrays[0].shape[1:]  # (d,) or (m, d)
    single = len(lead) == 1
    if not (1 <= len(lead) <= 2 and lead[-1] in (2, 3)):
        return None
    m, d = (1, lead[0]) if single else lead
    if not all(a.shape[1:] == lead for a in arrays):
        return None
    if not all(
        s.ndim == 2 and s.shape == t.shape and s.shape[1] == d
        for s, t in zip(srcs, dsts, strict=True)
    ):
        return None
    lengths = np.fromiter(map(len, arrays), np.int64, B)
    counts = np.fromiter(map(len, srcs), np.int64, B)
    if lengths.min() == 0 or counts.min() == 0 or not -m <= marker < m:
        return None
    try:
        check_cloud(radius, grid, d)
    except InvalidArgumentError:
        return None
    flat = np.concatenate(arrays).reshape(-1, m, d)
    src_flat, dst_flat = np.concatenate(srcs), np.concatenate(dsts)
    if not (
        np.isfinite(flat).all() and np.isfinite(src_flat).all() and np.isfinite(dst_flat).all()
    ):
        return None
    P, K = int(lengths.max()), int(counts.max())
    begin = np.cumsum(lengths) - lengths
    padded = flat[np.minimum(np.arange(P), lengths[:, None] - 1) + begin[:, None]]  # (B, P, m, d)
    rows = np.arange(K)
    real = rows < counts[:, None]  # (B, K)
    pick = np.where(real, rows + (np.cumsum(counts) - counts)[:, None], 0)
    src, dst = src_flat[pick], dst_flat[pick]
    src[~real] = 0.0
    dst[~real] = 0.0
    relaxations = int(lengths.sum()) * m * ((2 * box_half(radius, grid) + 1) ** d) ** 2
    # Items given the same template path and control point arrays (a study's row) share the
    # kernel's template work: numbered by the arrays' identity, alive for this call.
    seen: dict[tuple[int, int], int] = {}
    template_of = np.fromiter(
        (seen.setdefault((id(a), id(s)), len(seen)) for a, s in zip(arrays, srcs, strict=True)),
        np.int64,
        B,
    )
    out = fast.solve(
        padded,
        lengths,
        src,
        dst,
        counts,
        _NO_SHIFTS[d - 2],
        np.full(B, -1, np.int64),
        np.full((B, m, d), np.nan),
        lam,
        kernel == "linear",
        radius,
        grid,
        blend_of=np.full(B, displacement == "blend", np.int64),
        template_of=template_of,
        taut=refine == "taut",
        compiled=ready(wait=relaxations > _TWIN_WORK),
    )
    ok = out.reals[:, -1] > 0.5
    solved = _Solved(out.base, out.valid, grid, radius, partial(_warps_of, out, kernel), _CLEAN * B)
    mapped_all, routed_all = out.tracks[0], out.tracks[1]
    costs = out.reals[:, -1 - 2 * m : -1 - m]
    lattice_all = routed_all
    if refine == "taut":  # the kernel's _taut_padded
        routed_all, costs = out.tracks[3], out.reals[:, -1 - m : -1]
    plans: list = [None] * B
    for b, p in zip(np.flatnonzero(ok).tolist(), lengths[ok].tolist(), strict=True):
        routed, mapped, cost = routed_all[b, :p], mapped_all[b, :p], costs[b]
        lattice = lattice_all[b, :p]
        if single:
            routed, mapped, cost, lattice = routed[:, 0], mapped[:, 0], cost[0], lattice[:, 0]
        plans[b] = Plan(
            routed, mapped, srcs[b], dsts[b], cost, 0, True, _NONE, _NONE, (),
            (routed.copy(),), lattice, solved, b,
        )  # fmt: skip
    if not ok.all():
        rest = np.flatnonzero(~ok).tolist()
        again = _imitate_batch(
            [paths[i] for i in rest],
            [sources[i] for i in rest],
            [targets[i] for i in rest],
            **options,
            core=False,  # the compiled core just left them
        )
        for i, plan in zip(rest, again, strict=True):
            plans[i] = plan
    return plans


@cache
def _no_starts(m: int, d: int) -> np.ndarray:
    """(1, m, d) NaN: every marker starts at its warped first point (shared; the kernel only
    reads it, and a read-only array would be another compiled specialisation)."""
    return np.full((1, m, d), np.nan)


@dataclass
class _Task:
    """One problem of a batch while it is being solved."""

    path: np.ndarray  # (p, m, d)
    source: np.ndarray  # (k, d)
    target: np.ndarray  # (k, d)
    start: np.ndarray | None  # (m, d)
    waypoints: list[Waypoint]
    obstacles: list[Obstacle]
    pinned: set[int]
    shifts: dict[int, np.ndarray] = field(default_factory=dict)  # spread: step -> (d,) shift
    wp_steps: dict[int, int] = field(default_factory=dict)  # spread: waypoint -> its step
    correction: np.ndarray | None = None  # blend: (p, m, d) added to the warped path
    anchors: dict[int, np.ndarray] = field(default_factory=dict)  # IPA: step -> (d,) target


def imitate_batch(
    template_paths: Sequence[np.ndarray],
    template_points: Sequence[np.ndarray],
    task_points: Sequence[np.ndarray],
    *,
    waypoints: Sequence[Sequence[Waypoint] | np.ndarray | None] | None = None,
    obstacles: Sequence[Sequence[Obstacle] | np.ndarray | None] | None = None,
    starts: Sequence[np.ndarray | None] | None = None,
    waypoint_tolerance: float | None = None,
    lam: float = 0.0,
    kernel: Kernel = "thin_plate_spline",
    displacement: Displacement = "blend",
    adjust: Adjust = "pair",
    radius: float = 2.0,
    grid: float = 1.0,
    route: Route = "dp",
    refine: Refine = "taut",
    max_iterations: int = 10,
    marker: int = -1,
) -> list[Plan]:
    """``imitate`` for B problems at once; equal to looping ``imitate``, much faster.

    Item b is ``template_paths[b]`` ((p_b, d) or (p_b, m, d); p_b and k_b may vary, m and d
    not), ``template_points[b]``/``task_points[b]`` ((k_b, d)) and, optionally,
    ``waypoints[b]``, ``obstacles[b]``, ``starts[b]`` (None for none/default). Warps are fitted,
    applied and routed as one padded batch; IPA re-runs only the items that need it.
    """
    options = dict(
        lam=lam,
        kernel=kernel,
        displacement=displacement,
        adjust=adjust,
        radius=radius,
        grid=grid,
        route=route,
        refine=refine,
        max_iterations=max_iterations,
        marker=marker,
    )
    if waypoints is None and obstacles is None and starts is None and waypoint_tolerance is None:
        plans = _quick_batch(template_paths, template_points, task_points, options)
        if plans is not None:
            return plans
    return _imitate_batch(
        template_paths,
        template_points,
        task_points,
        waypoints=waypoints,
        obstacles=obstacles,
        starts=starts,
        waypoint_tolerance=waypoint_tolerance,
        **options,
    )


def _imitate_batch(
    template_paths, template_points, task_points, *, waypoints=None, obstacles=None,
    starts=None, waypoint_tolerance=None, lam, kernel, displacement, adjust, radius, grid,
    route, refine="taut", max_iterations, marker, core=True,
) -> list[Plan]:  # fmt: skip
    """``imitate_batch`` on the general path (IPA, constraints, starts, the numpy fallbacks);
    ``core=False`` plans on the numpy path only."""
    check_choice("route", route, ROUTES)
    if max_iterations < 0:
        raise InvalidArgumentError(f"imitate: max_iterations must be >= 0, got {max_iterations}")
    B = len(template_paths)
    if not B or len(template_points) != B or len(task_points) != B:
        raise InvalidArgumentError(
            "imitate: need as many template paths as template and task point sets"
        )
    tasks, single = _tasks(
        template_paths,
        template_points,
        task_points,
        waypoints,
        obstacles,
        starts,
        waypoint_tolerance,
    )
    m, d = tasks[0].path.shape[1:]
    if not -m <= marker < m:
        raise InvalidArgumentError(f"imitate: marker {marker} out of range for {m} marker(s)")
    check_choice("kernel", kernel, KERNELS)
    check_choice("adjust", adjust, ADJUSTS)
    check_choice("displacement", displacement, DISPLACEMENTS)
    check_choice("refine", refine, REFINES)
    clearance = max(radius, grid * np.sqrt(d) / 2)
    results: list[dict] = [{} for _ in range(B)]
    todo = list(range(B))
    for iteration in range(max_iterations + 1):
        _solve(
            [tasks[b] for b in todo],
            [results[b] for b in todo],
            lam,
            kernel,
            radius,
            grid,
            route,
            displacement,
            core,
        )
        if refine == "taut":
            _taut([tasks[b] for b in todo], [results[b] for b in todo], grid, marker)
        again = []
        for b in todo:
            task, res = tasks[b], results[b]
            res["iterations"] = iteration
            res.setdefault("routes", []).append(np.array(res["path"]))
            if not (task.waypoints or task.obstacles):
                res["check"] = None
                continue
            check = check_constraints(
                res["path"][:, marker], task.waypoints, task.obstacles, clearance
            )
            res["check"] = check
            if check.satisfied or iteration == max_iterations:
                continue
            if _adjust(task, check, res["path"][:, marker], marker, adjust):
                again.append(b)
            else:
                res["stuck"] = True
        todo = again
        if not todo:
            break
    return [_plan(r, one) for r, one in zip(results, single, strict=True)]


def _taut(tasks: list[_Task], results: list[dict], grid: float, marker: int) -> None:
    """Replace each result's routed path (p, m, d) by its taut path (``_taut_padded``, with
    ``marker``'s steps that IPA fixed held at their cells' points nearest their targets), its
    cost by the taut path's energy per marker; the grid points are kept as ``lattice``. One
    call for the batch, its routes padded to one length."""
    paths = [np.asarray(res["path"]) for res in results]
    lengths = np.array([len(x) for x in paths], np.int64)
    P, m = int(lengths.max()), paths[0].shape[1]
    pad = np.minimum(np.arange(P), lengths[:, None] - 1)  # (n, P): padded steps repeat the last
    routed = np.stack([x[i] for x, i in zip(paths, pad, strict=True)])
    mapped = np.stack([np.asarray(r["mapped"])[i] for r, i in zip(results, pad, strict=True)])
    hand = marker % m
    anchors = [
        (n * m + hand, step, target)
        for n, task in enumerate(tasks)
        for step, target in task.anchors.items()
    ]
    tight, cost = _taut_padded(routed, mapped, lengths, grid, anchors)
    for n, (res, path) in enumerate(zip(results, paths, strict=True)):
        res["lattice"], res["path"], res["cost"] = path, tight[n, : len(path)], cost[n]


def _taut_padded(routed, mapped, lengths, grid, anchors=()) -> tuple[np.ndarray, np.ndarray]:
    """``route.taut`` of padded routes (n, P, m, d) (``mapped`` the warped paths they follow,
    ``lengths`` (n,)), each marker's last point held at its cell's point nearest the warped
    end (the task's goal); ``anchors`` (route n·m + marker, step, target) as ``route.taut``'s.
    Returns the taut paths (n, P, m, d) and their energies (n, m)."""
    n, P, m, d = routed.shape
    rows = np.arange(n)
    ends = mapped[rows, lengths - 1].reshape(n * m, d)
    flat = routed.transpose(0, 2, 1, 3).reshape(n * m, P, d)
    tight = taut(flat, grid, np.repeat(lengths, m), anchors, ends)
    tight = tight.reshape(n, m, P, d).transpose(0, 2, 1, 3)
    steps = (np.diff(tight, axis=1) ** 2).sum(axis=3)  # (n, P-1, m)
    # summed in step order, so the padded steps' zeros leave a route's energy as it is alone
    cost = np.cumsum(steps, axis=1)[:, -1] if P > 1 else np.zeros((n, m))
    return tight, cost


def _tasks(
    paths, sources, targets, waypoints, obstacles, starts, tolerance
) -> tuple[list[_Task], list[bool]]:
    """Check the shapes of a batch's inputs; paths become (p, m, d). Values are checked later."""
    B = len(paths)
    waypoints = waypoints if waypoints is not None else [None] * B
    obstacles = obstacles if obstacles is not None else [None] * B
    starts = starts if starts is not None else [None] * B
    if not len(waypoints) == len(obstacles) == len(starts) == B:
        raise InvalidArgumentError(
            "imitate: waypoints, obstacles and starts need one entry per problem"
        )
    tasks, single = [], []
    shape = None
    for b in range(B):
        path = np.asarray(paths[b], dtype=float)
        if path.ndim == 2:
            path = path[:, None]
            single.append(True)
        else:
            single.append(False)
        if shape is None:
            shape = path.shape[1:]
            if path.ndim != 3 or shape[1] not in (2, 3):
                raise InvalidArgumentError(
                    f"template path {b}: shape {path.shape}, expected (p, d), (p, m, d)"
                )
        if path.shape[1:] != shape or len(path) == 0:
            raise InvalidArgumentError(
                f"template path {b}: shape {path.shape} does not fit (p, {shape})"
            )
        src = np.asarray(sources[b], dtype=float)
        dst = np.asarray(targets[b], dtype=float)
        if src.ndim != 2 or src.shape != dst.shape or src.shape[1] != shape[1] or not len(src):
            raise InvalidArgumentError(
                f"control points {b}: template {src.shape} and task {dst.shape}"
                f" must be (k, {shape[1]})"
            )
        start = starts[b]
        if start is not None:
            start = np.broadcast_to(np.asarray(start, dtype=float), shape).copy()
            if np.isinf(start).any() or (np.isnan(start).any(-1) != np.isnan(start).all(-1)).any():
                raise InvalidArgumentError(
                    f"start {b}: inf, or a marker with only some coordinates NaN"
                )
        if waypoints[b] is None and obstacles[b] is None and tolerance is None:
            wps, obs = [], []  # nothing to check (the common case of a batch)
        else:
            wps, obs = as_constraints(waypoints[b], obstacles[b], shape[1], tolerance)
        tasks.append(_Task(path, src, dst, start, wps, obs, set()))
    return tasks, single


def _solve(
    tasks: list[_Task],
    results: list[dict],
    lam,
    kernel,
    radius,
    grid,
    method,
    displacement="warp",
    core=True,
) -> None:
    """Warp, cloud and route a padded batch of tasks; results go into ``results``.

    The compiled core (``fast.solve``) plans the ``"dp"`` routes once its kernels are ready (the
    ``"blend"`` correction goes in as a shift of the warped path, like IPA's spread); the items
    it leaves (degenerate warps, bad values) and the other options take the numpy path.
    """
    padded = _pad(tasks)
    paths, lengths = padded[0], padded[1]
    m, d = paths.shape[2:]
    numpy = (tasks, results, padded, lam, kernel, radius, grid, method, displacement)
    if not (core and _FAST and method == "dp" and np.isfinite(lam) and lam >= 0) or numpy_only():
        return _solve_numpy(*numpy)
    check_cloud(radius, grid, d)
    # Until the kernels are compiled, small work runs their plain-Python twin (the same bits,
    # so a plan never depends on when it was made); large work waits for the kernels.
    relaxations = len(tasks) * m * paths.shape[1] * ((2 * box_half(radius, grid) + 1) ** d) ** 2
    compiled = ready(wait=relaxations > _TWIN_WORK)
    n, P = paths.shape[:2]
    starts = np.full((n, m, d), np.nan)
    shifts, shift_of = [], np.full(n, -1, np.int64)
    blend_of = np.zeros(n, np.int64)  # the kernel computes these items' blend corrections
    for i, t in enumerate(tasks):
        if t.start is not None:
            starts[i] = t.start.reshape(m, d)
        if displacement == "blend" and t.correction is None and not t.shifts:
            blend_of[i] = 1
            continue
        shift = _shift(t, lam, kernel, displacement)
        if shift is not None:
            shift_of[i] = len(shifts)
            shifts.append(np.zeros((P, m, d)))
            shifts[-1][: lengths[i]] = shift
    out = fast.solve(
        paths,
        lengths,
        padded[2],
        padded[3],
        padded[4],
        np.array(shifts) if shifts else _NO_SHIFTS[d - 2],
        shift_of,
        starts,
        lam,
        kernel == "linear",
        radius,
        grid,
        blend_of=blend_of,
        compiled=compiled,
    )
    ok = out["ok"]
    solved = _Solved(
        out["base"], out["valid"], grid, radius, partial(_warps_of, out, kernel), [()] * n
    )
    routed, mapped, cost = out["path"], out["mapped"], out["cost"]
    for i, (good, p) in enumerate(zip(ok.tolist(), lengths.tolist(), strict=True)):
        if not good:
            continue
        t, res = tasks[i], results[i]
        if blend_of[i]:
            t.correction = out["correction"][i, :p]
        _store(res, t, i, routed[i, :p], mapped[i, :p], cost[i], solved)
    if not ok.all():
        rest = np.flatnonzero(~ok)
        again = [tasks[i] for i in rest]
        _solve_numpy(
            again,
            [results[i] for i in rest],
            _pad(again),
            lam,
            kernel,
            radius,
            grid,
            method,
            displacement,
        )
    return None


def _warps_of(out: fast.Solution, kernel: Kernel) -> WarpBatch:
    """The ``WarpBatch`` of the compiled core's solution ``out`` (every warp a regular TPS)."""
    n, K = out.shape[:2]
    mask = np.arange(K)[None, :] < out.counts[:, None]
    return WarpBatch(
        out["centre"],
        out["scale"],
        out["control"],
        out["weights"],
        out["affine"],
        mask,
        out["energy"],
        ["tps"] * n,
        [()] * n,
        kernel,
    )


def _shift(task: _Task, lam: float, kernel: Kernel, displacement: str) -> np.ndarray | None:
    """What is added to a task's warped path (p, m, d): the ``"blend"`` correction plus IPA's
    ``"spread"`` shift (None when neither applies). The correction is computed once, from the
    task's own control points (before any IPA pair), and kept on the task."""
    if displacement == "blend" and task.correction is None:
        warp = fit_warps(task.source[None], task.target[None], lam=lam, kernel=kernel)
        d = task.path.shape[-1]
        mapped = warp.apply(task.path.reshape(1, -1, d)).reshape(task.path.shape)
        per_marker = blend_correction(task.path.swapaxes(0, 1), mapped.swapaxes(0, 1))
        task.correction = per_marker.swapaxes(0, 1)
    shift = task.correction if displacement == "blend" else None
    if task.shifts:
        spread = spread_shift(len(task.path), task.shifts)[:, None]  # every marker alike
        shift = spread if shift is None else shift + spread
    return shift


def _pad(tasks: list[_Task]) -> tuple[np.ndarray, ...]:
    """Padded paths (n, P, m, d) (past each length its last point), lengths (n,), control points
    (n, K, d) (past each count 0) and counts (n,) of a batch; NaN or inf in a path raises."""
    n = len(tasks)
    m, d = tasks[0].path.shape[1:]
    lengths = np.array([len(t.path) for t in tasks], np.int64)
    counts = np.array([len(t.source) for t in tasks], np.int64)
    P, K = lengths.max(), counts.max()
    if n == 1:
        paths, src, dst = tasks[0].path[None], tasks[0].source[None], tasks[0].target[None]
    else:
        paths = np.empty((n, P, m, d))
        src = np.zeros((n, K, d))
        dst = np.zeros((n, K, d))
        for i, t in enumerate(tasks):
            paths[i, : lengths[i]] = t.path
            src[i, : counts[i]] = t.source
            dst[i, : counts[i]] = t.target
        if lengths.min() < P:
            pad = np.arange(P)[None, :] >= lengths[:, None]
            paths[pad] = paths[np.arange(n), lengths - 1].repeat(P - lengths, axis=0)
    if not np.isfinite(paths).all():
        bad = ~np.isfinite(paths).all((1, 2, 3))
        raise InvalidArgumentError(
            f"template path {int(np.flatnonzero(bad)[0])}: contains NaN or inf"
        )
    return paths, lengths, src, dst, counts


def _solve_numpy(
    tasks, results, padded, lam, kernel, radius, grid, method, displacement="warp"
) -> None:
    """``_solve`` one numpy call at a time over the whole batch: the oracle of the fast path."""
    paths, lengths, src, dst, counts = padded
    n, P, m, d = paths.shape
    K = src.shape[1]
    warps = fit_warps(src, dst, np.arange(K)[None, :] < counts[:, None], lam=lam, kernel=kernel)
    mapped = warps.apply(paths.reshape(n, P * m, d)).reshape(n, P, m, d)
    for i, t in enumerate(tasks):
        shift = _shift(t, lam, kernel, displacement)
        if shift is not None:
            mapped[i, : lengths[i]] += shift
    by_marker = mapped.transpose(0, 2, 1, 3)  # (n, m, P, d): one route per marker
    cloud = candidate_cloud(by_marker, radius, grid)
    starts = by_marker[:, :, 0].copy()
    for i, t in enumerate(tasks):
        if t.start is not None:
            known = ~np.isnan(t.start.reshape(m, d)).any(-1)  # NaN rows keep the warped start
            starts[i, known] = t.start.reshape(m, d)[known]
    flat = Cloud(cloud.base.reshape(n * m, P, d), cloud.valid.reshape(n * m, P, -1), grid, radius)
    routed, cost = route(
        flat, starts.reshape(n * m, d), method=method, lengths=np.repeat(lengths, m)
    )
    routed = routed.reshape(n, m, P, d).transpose(0, 2, 1, 3)
    solved = _Solved(cloud.base, cloud.valid, grid, radius, lambda: warps, warps.warnings)
    cost = cost.reshape(n, m)
    for i, t in enumerate(tasks):
        p = lengths[i]
        _store(results[i], t, i, routed[i, :p], mapped[i, :p], cost[i], solved)


def _store(res: dict, task: _Task, index: int, path, mapped, cost, solved: _Solved) -> None:
    """Put one solved item's arrays (its route, warped path, cost) into its result."""
    res["path"], res["mapped"], res["cost"] = path, mapped, cost
    res["solved"], res["index"] = solved, index
    res["source"], res["target"] = task.source, task.target


def _adjust(task: _Task, check: Check, route: np.ndarray, marker: int, how: str) -> bool:
    """Fix the unmet constraints for the next re-warp; False when nothing could be changed.

    "pair": new control pairs (``_add_pairs``). "spread": each fix (step → target) adds the
    route's miss at that step to the step's shift (``spread_shift``); a waypoint keeps the step
    it was first fixed at, an obstacle fixes its deepest offending step of this iteration.
    """
    if how == "pair":
        return _add_pairs(task, check, marker)
    unmet = np.flatnonzero(~check.waypoints_met) if len(route) > 1 else np.zeros(0, int)
    steps = list(check.steps)
    for n, i in enumerate(unmet):
        steps[n] = task.wp_steps.setdefault(int(i), steps[n])
    for step, target in zip(steps, check.targets, strict=True):
        task.shifts[step] = task.shifts.get(step, 0.0) + target - route[step]
        task.anchors[step] = target
    return bool(steps)


def _add_pairs(task: _Task, check: Check, marker: int) -> bool:
    """Append IPA control pairs for the unmet constraints; False when none can be added."""
    added = False
    scale = max(float(np.ptp(task.source, axis=0).max()), 1.0)
    for step, target in zip(check.steps, check.targets, strict=True):
        task.anchors.setdefault(step, target)
        point = task.path[step, marker]
        if task.correction is not None:  # the warp must take the point to target - correction
            target = target - task.correction[step, marker]
        if step in task.pinned or (np.abs(task.source - point).max(1) <= 1e-9 * scale).any():
            continue  # already a control point: pairing it again could only contradict
        task.pinned.add(step)
        task.source = np.vstack([task.source, point])
        task.target = np.vstack([task.target, target])
        added = True
    return added


def _plan(res: dict, single: bool) -> Plan:
    """Assemble the Plan of one finished task; (p, d) inputs get (p, d) outputs."""
    check: Check | None = res["check"]
    solved: _Solved = res["solved"]
    index: int = res["index"]
    notes = list(solved.warnings[index])
    converged = check is None or check.satisfied
    if not converged:
        unmet = int((~check.waypoints_met).sum() + (~check.obstacles_clear).sum())
        why = "no new control pair could be added" if res.get("stuck") else "iteration cap"
        notes.append(
            f"IPA: {unmet} constraint(s) unmet after {res['iterations']} re-warp(s) ({why})"
        )
    path, mapped, cost = res["path"], res["mapped"], res["cost"]
    lattice = res.get("lattice", path)
    routes = tuple(res["routes"])
    if single:
        path, mapped, cost, lattice = path[:, 0], mapped[:, 0], cost[0], lattice[:, 0]
        routes = tuple(r[:, 0] for r in routes)
    return Plan(
        path=path,
        mapped=mapped,
        control_source=res["source"],
        control_target=res["target"],
        cost=cost,
        ipa_iterations=res["iterations"],
        converged=converged,
        waypoints_met=_NONE if check is None else check.waypoints_met,
        obstacles_clear=_NONE if check is None else check.obstacles_clear,
        warnings=tuple(notes),
        routes=routes,
        lattice=lattice,
        _solved=solved,
        _index=index,
    )
