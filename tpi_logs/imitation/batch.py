"""The general planner behind ``imitate`` and ``imitate_batch``: any batch, any options.

Warps are fitted, applied and routed as one padded batch (on the compiled core, ``fast.solve``,
where it handles the options; else on the numpy path, its oracle), then Iterative Plan
Adjustment re-runs only the items with an unmet waypoint or obstacle: a new control pair
(``adjust="pair"``, the paper's step) or a smooth shift of the warped path (``"spread"``) per
unmet constraint, until all are met, nothing can be added or ``max_iterations`` is reached.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import numpy as np

from tpi_logs.choices import (
    ADJUSTS,
    DISPLACEMENTS,
    KERNELS,
    REFINES,
    ROUTES,
    Kernel,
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
from tpi_logs.imitation.displacement import (
    anchored_correction,
    blend_correction,
    rigid_beyond_start,
    rigid_beyond_start_batch,
    scaled_correction,
)
from tpi_logs.imitation.result import Plan, Solved
from tpi_logs.imitation.route import route, taut
from tpi_logs.imitation.warp import WarpBatch, fit_warps

FAST = True  # plan on the compiled core when it handles the options (tests turn it off)
TWIN_WORK = 8e6  # DP cell pairs (steps × box²) up to which the Python twin plans meanwhile
NO_SHIFTS = (np.zeros((0, 1, 1, 2)), np.zeros((0, 1, 1, 3)))  # no item has a shift
NONE = np.zeros(0, bool)
NONE.flags.writeable = False
_MINUS_ONE, _ZERO, _ONE = (np.full(1, v, np.int64) for v in (-1, 0, 1))
CLEAN = ((),)  # the warnings of one regular warp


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
    sized: bool | None = None  # "auto": whether it takes the size law (``_displacement``)
    marker: int = -1  # the marker the constraints act on
    anchors: dict[int, np.ndarray] = field(default_factory=dict)  # IPA: step -> (d,) target


def plan_batch(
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
    for task in tasks:
        task.marker = marker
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
    if displacement == "auto":
        _decide_sized(tasks, padded)
    numpy = (tasks, results, padded, lam, kernel, radius, grid, method, displacement)
    if not (core and FAST and method == "dp" and np.isfinite(lam) and lam >= 0) or numpy_only():
        return _solve_numpy(*numpy)
    check_cloud(radius, grid, d)
    # Until the kernels are compiled, small work runs their plain-Python twin (the same bits,
    # so a plan never depends on when it was made); large work waits for the kernels.
    relaxations = len(tasks) * m * paths.shape[1] * ((2 * box_half(radius, grid) + 1) ** d) ** 2
    compiled = ready(wait=relaxations > TWIN_WORK)
    n, P = paths.shape[:2]
    starts = np.full((n, m, d), np.nan)
    shifts, shift_of = [], np.full(n, -1, np.int64)
    blend_of = np.zeros(n, np.int64)  # the kernel computes these items' blend corrections
    for i, t in enumerate(tasks):
        if t.start is not None:
            starts[i] = t.start.reshape(m, d)
        if _displacement(t, displacement) == "blend" and t.correction is None and not t.shifts:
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
        np.array(shifts) if shifts else NO_SHIFTS[d - 2],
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
    solved = Solved(
        out["base"], out["valid"], grid, radius, partial(warps_of, out, kernel), [()] * n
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


def warps_of(out: fast.Solution, kernel: Kernel) -> WarpBatch:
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


def _decide_sized(tasks: list[_Task], padded: tuple[np.ndarray, ...]) -> None:
    """``_displacement``'s decision for every task of a padded batch not yet decided, at once
    (``displacement.rigid_beyond_start_batch``, the single test's result item by item)."""
    todo = [i for i, t in enumerate(tasks) if t.sized is None]
    if todo:
        paths, _, src, dst, counts = padded
        sized = rigid_beyond_start_batch(paths[todo, 0], src[todo], dst[todo], counts[todo])
        for i, one in zip(todo, sized.tolist(), strict=True):
            tasks[i].sized = one


def _displacement(task: _Task, displacement: str) -> str:
    """The displacement model a task takes: ``"auto"`` is ``"scaled"`` where the control points
    beyond the start moved as one rigid body (``displacement.rigid_beyond_start``), ``"anchored"``
    (``displacement.anchored_correction``) there when the task has waypoints, else ``"blend"``;
    decided once, on the task's own control points (before any IPA pair), and kept on the task."""
    if displacement != "auto":
        return displacement
    if task.sized is None:
        task.sized = rigid_beyond_start(task.path, task.source, task.target)
    if not task.sized:
        return "blend"
    return "anchored" if task.waypoints else "scaled"


def _shift(task: _Task, lam: float, kernel: Kernel, displacement: str) -> np.ndarray | None:
    """What is added to a task's warped path (p, m, d): the ``"blend"`` or ``"scaled"``
    correction plus IPA's ``"spread"`` shift (None when neither applies). The correction is
    computed once, from the task's own control points (before any IPA pair), and kept on the
    task."""
    displacement = _displacement(task, displacement)
    if displacement == "blend" and task.correction is None:
        warp = fit_warps(task.source[None], task.target[None], lam=lam, kernel=kernel)
        d = task.path.shape[-1]
        mapped = warp.apply(task.path.reshape(1, -1, d)).reshape(task.path.shape)
        per_marker = blend_correction(task.path.swapaxes(0, 1), mapped.swapaxes(0, 1))
        task.correction = per_marker.swapaxes(0, 1)
    elif displacement == "scaled" and task.correction is None:
        task.correction = scaled_correction(task.path, task.source, task.target, lam, kernel)
    elif displacement == "anchored" and task.correction is None:
        task.correction = anchored_correction(
            task.path, task.source, task.target, [w.position for w in task.waypoints],
            task.marker, lam, kernel,
        )  # fmt: skip
    shift = task.correction if displacement != "warp" else None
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
    solved = Solved(cloud.base, cloud.valid, grid, radius, lambda: warps, warps.warnings)
    cost = cost.reshape(n, m)
    for i, t in enumerate(tasks):
        p = lengths[i]
        _store(results[i], t, i, routed[i, :p], mapped[i, :p], cost[i], solved)


def _store(res: dict, task: _Task, index: int, path, mapped, cost, solved: Solved) -> None:
    """Put one solved item's arrays (its route, warped path, cost) into its result."""
    res["path"], res["mapped"], res["cost"] = path, mapped, cost
    res["solved"], res["index"] = solved, index
    res["source"], res["target"] = task.source, task.target


def _adjust(task: _Task, check: Check, route: np.ndarray, marker: int, how: str) -> bool:
    """Fix the unmet constraints for the next re-warp; False when nothing could be changed.

    "pair": new control pairs (``_add_pairs``); "neighbourhood": also at the steps beside each
    fixed one (``_neighbours``). "spread": each fix (step → target) adds the
    route's miss at that step to the step's shift (``spread_shift``); a waypoint keeps the step
    it was first fixed at, an obstacle fixes its deepest offending step of this iteration.
    """
    if how == "pair":
        return _add_pairs(task, check, marker)
    if how == "neighbourhood":
        return _add_pairs(task, _neighbours(check, route), marker)
    unmet = np.flatnonzero(~check.waypoints_met) if len(route) > 1 else np.zeros(0, int)
    steps = list(check.steps)
    for n, i in enumerate(unmet):
        steps[n] = task.wp_steps.setdefault(int(i), steps[n])
    for step, target in zip(steps, check.targets, strict=True):
        task.shifts[step] = task.shifts.get(step, 0.0) + target - route[step]
        task.anchors[step] = target
    return bool(steps)


NEIGHBOUR_SPACING = 0.03  # "neighbourhood": the extra pairs' distance from the fixed step


def _neighbours(check: Check, route: np.ndarray) -> Check:
    """``check`` with, for each fix (step l → target), the steps l ± h (h = ``NEIGHBOUR_SPACING``
    of the route's steps, at least 1) fixed too, each moved by l's offset (target - route[l]),
    so the stretch of path around l is carried onto the target rather than bent to it."""
    p = len(route)
    h = max(1, round(NEIGHBOUR_SPACING * (p - 1)))
    steps, targets = list(check.steps), list(check.targets)
    for step, target in zip(check.steps, check.targets, strict=True):
        for other in (step - h, step + h):
            if 0 < other < p - 1 and other not in steps:
                steps.append(other)
                targets.append(route[other] + (target - route[step]))
    return Check(check.waypoints_met, check.obstacles_clear, steps, targets)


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
    solved: Solved = res["solved"]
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
        waypoints_met=NONE if check is None else check.waypoints_met,
        obstacles_clear=NONE if check is None else check.obstacles_clear,
        warnings=tuple(notes),
        routes=routes,
        lattice=lattice,
        _solved=solved,
        _index=index,
    )
