"""The compiled planner core against its oracle, the numpy path: same routes, paths within 1e-9.

Every test plans the same problems twice, once with the compiled core (``fast.solve``, checked
to have run) and once on the numpy path (``batch.FAST`` off), and compares every field of the
plans. Random and hypothesis-generated problems cover 2-D and 3-D, several markers, batches of
different lengths and control point counts, λ, both kernels, every displacement, starts,
waypoints and obstacles with both IPA rules; degenerate control points and the single-pass route
fall back.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tpi_logs import Obstacle, Plan, Waypoint, imitate, imitate_batch
from tpi_logs.compiled import ready
from tpi_logs.imitation import batch, fast, kernels
from tpi_logs.imitation import quick as quick_module
from tpi_logs.imitation import route as route_module
from tpi_logs.imitation.cloud import candidate_cloud

SETTINGS = settings(max_examples=40, deadline=None)
TOL = 1e-9


@pytest.fixture(autouse=True)
def compiled_kernels() -> None:
    ready(wait=True)


class Spy:
    """Counts the items ``fast.solve`` planned (``ok``) and left to the numpy path."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.planned = self.left = 0
        solve = fast.solve

        def spy(*args, **kwargs):
            out = solve(*args, **kwargs)
            self.planned += int(out["ok"].sum())
            self.left += int((~out["ok"]).sum())
            return out

        monkeypatch.setattr(fast, "solve", spy)


def both(monkeypatch: pytest.MonkeyPatch, run) -> tuple[list[Plan], list[Plan], Spy]:
    """``run()`` (a list of plans) on the compiled core, then on the numpy path."""
    spy = Spy(monkeypatch)
    quick = run()
    with monkeypatch.context() as patch:
        patch.setattr(batch, "FAST", False)
        slow = run()
    return quick, slow, spy


def assert_same(quick: Plan, slow: Plan) -> None:
    """Routes' grid points equal step for step (the start within TOL), every other field (the taut
    path through them too) within TOL, relative to the size of the warped path's coordinates
    when they exceed 1 (a wild extrapolation amplifies rounding like any other difference of
    large numbers)."""
    tol = TOL * max(1.0, float(np.abs(slow.mapped).max()))
    np.testing.assert_array_equal(quick.lattice[1:], slow.lattice[1:])
    np.testing.assert_allclose(quick.lattice[:1], slow.lattice[:1], rtol=0, atol=tol)
    np.testing.assert_allclose(quick.path, slow.path, rtol=0, atol=tol)
    np.testing.assert_allclose(quick.mapped, slow.mapped, rtol=0, atol=tol)
    np.testing.assert_allclose(quick.cost, slow.cost, rtol=TOL, atol=TOL)
    np.testing.assert_array_equal(quick.control_source, slow.control_source)
    # IPA's pair targets are moved by the blend correction, which agrees within tol
    np.testing.assert_allclose(quick.control_target, slow.control_target, rtol=0, atol=tol)
    assert quick.ipa_iterations == slow.ipa_iterations
    assert quick.converged == slow.converged
    np.testing.assert_array_equal(quick.waypoints_met, slow.waypoints_met)
    np.testing.assert_array_equal(quick.obstacles_clear, slow.obstacles_clear)
    assert quick.warnings == slow.warnings
    assert len(quick.routes) == len(slow.routes)
    for a, b in zip(quick.routes, slow.routes, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=tol)
    np.testing.assert_array_equal(quick.cloud.base, slow.cloud.base)
    np.testing.assert_array_equal(quick.cloud.valid, slow.cloud.valid)
    qw, sw = quick.warp, slow.warp
    assert (qw.kind, qw.kernel, qw.warnings) == (sw.kind, sw.kernel, sw.warnings)
    for name in ("centre", "control", "weights", "affine"):
        np.testing.assert_allclose(getattr(qw, name), getattr(sw, name), rtol=1e-9, atol=TOL)
    assert qw.scale == pytest.approx(sw.scale, rel=1e-12)
    assert quick.bending_energy == pytest.approx(slow.bending_energy, rel=1e-7, abs=TOL)
    x = np.random.default_rng(0).uniform(-1, 1, (5, qw.dim)) * qw.scale + qw.centre
    far = sw.apply(x)
    np.testing.assert_allclose(qw.apply(x), far, rtol=0, atol=TOL * max(1, np.abs(far).max()))


def problem(rng: np.random.Generator, d: int, m: int, p: int, k: int, unit: float):
    """A wavy template path (p, m, d) or (p, d), k control points and a perturbed task."""
    t = np.linspace(0.0, 1.0, p)[:, None]
    start, goal = rng.uniform(10, 60, d), rng.uniform(120, 200, d)
    wave = rng.normal(0, 15, d) * np.sin(np.pi * t * rng.uniform(1, 3))
    path = start + t * (goal - start) + wave
    path = path[:, None] + rng.normal(0, 5, (1, m, d)) if m > 1 else path
    points = np.vstack([start, goal, rng.uniform(0, 220, (k - 2, d))])
    task = points + rng.normal(0, 6, points.shape) + rng.uniform(-15, 15, d)
    return path * unit, points * unit, task * unit


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("kernel", ["thin_plate_spline", "linear"])
@pytest.mark.parametrize("displacement", ["warp", "blend", "scaled", "auto"])
def test_random_batches_equal_the_numpy_path(
    monkeypatch, d: int, kernel: str, displacement: str
) -> None:
    rng = np.random.default_rng(d)
    unit = 1.0 if d == 2 else 1e-3
    for m in (1, 3):
        items = [
            problem(rng, d, m, int(rng.integers(1, 40)), int(rng.integers(d + 1, 12)), unit)
            for _ in range(12)
        ]
        lam = float(rng.choice([0.0, 0.5]))
        paths, points, tasks = zip(*items, strict=True)

        def run(paths=paths, points=points, tasks=tasks, lam=lam):
            return imitate_batch(
                paths,
                points,
                tasks,
                lam=lam,
                kernel=kernel,
                displacement=displacement,
                radius=2 * unit,
                grid=unit,
            )

        quick, slow, spy = both(monkeypatch, run)
        assert spy.planned == len(items) and spy.left == 0
        for a, b in zip(quick, slow, strict=True):
            assert_same(a, b)


@st.composite
def constrained(draw):
    """A single plan with options drawn: dimension, markers, radius, grid, λ, kernel, start,
    waypoints and obstacles near the path, IPA rule and cap."""
    d = draw(st.sampled_from([2, 3]))
    m = draw(st.sampled_from([1, 2]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    unit = draw(st.sampled_from([1.0, 0.5, 1e-3]))
    p = draw(st.integers(2, 50))
    k = draw(st.integers(d + 1, 10))
    path, points, task = problem(rng, d, m, p, k, unit)
    hand = path if m == 1 else path[:, -1]
    n_wp, n_ob = draw(st.integers(0, 2)), draw(st.integers(0, 2))
    steps = rng.integers(0, p, n_wp + n_ob)
    waypoints = [
        Waypoint(hand[s] + rng.normal(0, 8 * unit, d), tolerance=float(rng.uniform(0.5, 3) * unit))
        for s in steps[:n_wp]
    ]
    obstacles = [
        Obstacle(hand[s] + rng.normal(0, 3 * unit, d), float(rng.uniform(2, 8) * unit))
        for s in steps[n_wp:]
    ]
    start = None
    if draw(st.booleans()):
        start = task[0] + rng.normal(0, 2 * unit, d)
        if m > 1:
            start = np.tile(start, (m, 1))
            start[0] = np.nan  # this marker keeps its warped start
    options = dict(
        waypoints=waypoints,
        obstacles=obstacles,
        start=start,
        lam=draw(st.sampled_from([0.0, 0.1, 2.0])),
        kernel=draw(st.sampled_from(["thin_plate_spline", "linear"])),
        displacement=draw(st.sampled_from(["warp", "blend", "scaled", "auto"])),
        adjust=draw(st.sampled_from(["pair", "spread", "neighbourhood"])),
        radius=draw(st.sampled_from([0.4, 1.0, 2.0, 3.5])) * unit,
        grid=unit,
        max_iterations=draw(st.integers(0, 6)),
    )
    return path, points, task, options


@SETTINGS
@given(case=constrained())
def test_hypothesis_plans_with_waypoints_and_obstacles_equal_the_numpy_path(case) -> None:
    path, points, task, options = case
    with pytest.MonkeyPatch.context() as monkeypatch:
        quick, slow, spy = both(monkeypatch, lambda: [imitate(path, points, task, **options)])
    assert spy.planned >= 1 and spy.left == 0
    assert_same(quick[0], slow[0])


@st.composite
def unconstrained(draw):
    """A single plan without constraints (``imitate``'s quick path): dimension, markers, radius,
    grid, λ, kernel, displacement and start drawn."""
    d = draw(st.sampled_from([2, 3]))
    m = draw(st.sampled_from([1, 3]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    unit = draw(st.sampled_from([1.0, 0.5, 1e-3]))
    path, points, task = problem(
        rng, d, m, draw(st.integers(1, 60)), draw(st.integers(d + 1, 10)), unit
    )
    start = None
    if draw(st.booleans()):
        start = task[0] + rng.normal(0, 2 * unit, d)
        if m > 1:
            start = np.tile(start, (m, 1))
            start[-1] = np.nan  # this marker keeps its warped start
    options = dict(
        start=start,
        lam=draw(st.sampled_from([0.0, 0.1, 2.0])),
        kernel=draw(st.sampled_from(["thin_plate_spline", "linear"])),
        displacement=draw(st.sampled_from(["warp", "blend", "auto"])),
        radius=draw(st.sampled_from([0.0, 0.4, 1.0, 2.0, 3.5])) * unit,
        grid=unit,
        refine=draw(st.sampled_from(["taut", "lattice"])),
    )
    return path, points, task, options


@SETTINGS
@given(case=unconstrained())
def test_hypothesis_quick_single_plans_equal_the_numpy_path(case) -> None:
    path, points, task, options = case
    with pytest.MonkeyPatch.context() as monkeypatch:
        made = []
        quick_path = quick_module.quick_plan
        spied = lambda *a: made.append(quick_path(*a)) or made[-1]  # noqa: E731
        monkeypatch.setattr(quick_module, "quick_plan", spied)
        quick, slow, spy = both(monkeypatch, lambda: [imitate(path, points, task, **options)])
    assert made[0] is not None and spy.planned == 1 and spy.left == 0  # planned by quick_plan
    assert_same(quick[0], slow[0])
    assert quick[0].routes[0] is not quick[0].path  # a copy, as imitate_batch's
    np.testing.assert_array_equal(quick[0].routes[0], quick[0].path)


def test_the_quick_path_leaves_what_it_cannot_plan_to_imitate_batch(monkeypatch) -> None:
    """Degenerate control points, bad values and bad arguments: the plan or the error of the
    general path (quick returns None for each)."""
    path, points, task = problem(np.random.default_rng(8), 2, 1, 30, 6, 1.0)
    line = np.outer(np.linspace(0, 1, 4), [100.0, 50.0]) + 10  # collinear
    quick, slow, spy = both(monkeypatch, lambda: [imitate(path, line, line + 3)])
    assert spy.planned == 0 and spy.left == 2  # left by the quick path, then by imitate_batch
    assert_same(quick[0], slow[0])
    assert quick[0].warp.kind == "similarity"
    bad = [
        (dict(kernel="cubic"), "kernel"),
        (dict(displacement="both"), "displacement"),
        (dict(adjust="none"), "adjust"),
        (dict(route="fastest"), "route"),
        (dict(max_iterations=-1), "max_iterations"),
        (dict(marker=1), "marker"),
        (dict(radius=-1.0), "radius"),
        (dict(grid=0.0), "grid"),
        (dict(start=[np.nan, 1.0]), "start"),
    ]
    for options, word in bad:
        with pytest.raises(ValueError, match=word):
            imitate(path, points, task, **options)
    with pytest.raises(ValueError, match="template path 0: contains NaN"):
        imitate(np.where(path == path[3, 0], np.nan, path), points, task)
    with pytest.raises(ValueError, match="control points"):
        imitate(path, points[:, :1], task)


def test_the_quick_batch_leaves_bad_input_to_the_general_path_errors() -> None:
    """Bad values and shapes in a batch without constraints: the general path's errors, which
    name the item."""
    paths, points, tasks = _batch_of(5)
    nan = [p.copy() for p in paths]
    nan[3][4, 1] = np.nan
    with pytest.raises(ValueError, match="template path 3: contains NaN"):
        imitate_batch(nan, points, tasks)
    with pytest.raises(ValueError, match="template path 2: shape"):
        imitate_batch([*paths[:2], paths[2][:, :1], *paths[3:]], points, tasks)
    with pytest.raises(ValueError, match="control points 1"):
        imitate_batch(paths, [*points[:1], points[1][:2], *points[2:]], tasks)
    with pytest.raises(ValueError, match="NaN or inf"):
        imitate_batch(paths, points, [*tasks[:4], np.where(tasks[4] > 100, np.inf, tasks[4])])
    with pytest.raises(ValueError, match="radius"):
        imitate_batch(paths, points, tasks, radius=1e6)
    with pytest.raises(ValueError, match="as many template paths"):
        imitate_batch(paths, points[:4], tasks)


def test_degenerate_control_points_fall_back_to_the_numpy_path(monkeypatch) -> None:
    rng = np.random.default_rng(5)
    path, points, task = problem(rng, 2, 1, 30, 6, 1.0)
    line = np.outer(np.linspace(0, 1, 4), [100.0, 50.0]) + 10  # collinear
    twice = np.vstack([points, points[2]])  # a duplicate template point
    near = np.vstack([points[:3], points[:3] + 1e-8])  # near-duplicates: left to numpy
    sources = [points, line, twice, near]
    targets = [task, line + 3, np.vstack([task, task[2] + 1]), np.vstack([task[:3]] * 2)]
    quick, slow, spy = both(monkeypatch, lambda: imitate_batch([path] * 4, sources, targets))
    assert spy.planned == 1 and spy.left == 3
    for a, b in zip(quick, slow, strict=True):
        assert_same(a, b)
    assert quick[1].warp.kind == "similarity" and quick[2].warnings


def test_the_single_pass_route_takes_the_numpy_path(monkeypatch) -> None:
    path, points, task = problem(np.random.default_rng(6), 2, 1, 40, 8, 1.0)
    quick, slow, spy = both(monkeypatch, lambda: [imitate(path, points, task, route="single-pass")])
    assert spy.planned == spy.left == 0
    assert_same(quick[0], slow[0])


def test_bad_values_raise_the_numpy_path_errors(monkeypatch) -> None:
    path, points, task = problem(np.random.default_rng(7), 2, 1, 20, 6, 1.0)
    with pytest.raises(ValueError, match="too fine"):
        imitate(path * 1e12, points * 1e12, task * 1e12, grid=1e-6, radius=1e-6)
    with pytest.raises(ValueError, match="radius"):
        imitate(path, points, task, radius=100.0)
    with pytest.raises(ValueError, match="NaN or inf"):
        imitate(path, points, np.where(task == task[0, 0], np.inf, task))


@pytest.mark.parametrize("d", [2, 3])
def test_the_kernel_cloud_is_the_numpy_cloud(d: int) -> None:
    """``kernels.cloud_steps`` (each line's run of cells around its middle) gives the cells,
    offsets (Fortran order) and counts of ``candidate_cloud``, also for points on the grid and
    exactly half a step off it (ties of the nearest grid point) and radii of 0.5-3 steps."""
    rng = np.random.default_rng(50 + d)
    for radius in (0.5, 1.0, 1.7, 2.0, 2.5, 3.0):
        grid = float(rng.choice([1.0, 0.5, 1e-3]))
        p = 60
        mapped = np.cumsum(rng.normal(0, grid, (p, d)), axis=0)
        mapped[::3] = np.round(mapped[::3] / grid) * grid  # on the grid
        mapped[1::3] = (np.floor(mapped[1::3] / grid) + 0.5) * grid  # half a step off it
        cloud = candidate_cloud(mapped, radius * grid, grid)
        half, S = cloud.half, 2 * cloud.half + 1
        base = np.zeros((p, d), np.int64)
        valid = np.zeros((p, S**d), bool)
        counts = np.zeros(p, np.int64)
        where = np.zeros((p, d, S**d))
        room = float(radius**2 * (1 + 1e-12))
        args = (mapped[:, None].copy(), p, 0, grid, room, half, base, valid, counts, where)
        assert kernels.cloud_steps(*args, np.empty((d + 1, S)))
        np.testing.assert_array_equal(base, cloud.base)
        np.testing.assert_array_equal(valid, cloud.valid)
        np.testing.assert_array_equal(counts, cloud.valid.sum(1))
        order = route_module._fortran(half, d)
        for step in range(p):
            cells = order[cloud.valid[step][order]]  # the valid cells in Fortran order
            np.testing.assert_array_equal(where[step, :, : counts[step]].T, cloud.offsets[cells])


@pytest.mark.parametrize("d", [2, 3])
def test_the_numpy_twins_of_the_route_kernels_give_the_same_routes(d: int) -> None:
    rng = np.random.default_rng(10 + d)
    for _ in range(10):
        n, p = int(rng.integers(1, 6)), int(rng.integers(2, 40))
        grid = float(rng.choice([1.0, 0.7, 1e-3]))
        mapped = np.cumsum(rng.normal(0, 1.5 * grid, (n, p, d)), axis=1)
        cloud = candidate_cloud(mapped, grid * rng.uniform(0.3, 2.5), grid)
        lengths = rng.integers(1, p + 1, n).astype(np.int64)
        base, valid = np.ascontiguousarray(cloud.base), np.ascontiguousarray(cloud.valid)
        start, offsets = np.ascontiguousarray(mapped[:, 0]), cloud.offsets
        first = kernels.first_costs(base, start, grid, offsets)
        np.testing.assert_array_equal(
            first, route_module._first_costs_numpy(base, start, grid, offsets)
        )
        order = route_module._fortran(cloud.half, d)
        cost, cells = kernels.dp_kernel(first, base, valid, offsets, order, lengths)
        twin_cost, twin_cells = route_module._dp_numpy(first, base, valid, offsets, order, lengths)
        np.testing.assert_array_equal(cost, twin_cost)
        np.testing.assert_array_equal(cells, twin_cells)
        np.testing.assert_array_equal(
            kernels.assemble(base, cells, offsets, grid, start, lengths),
            route_module._assemble_numpy(base, cells, offsets, grid, start, lengths),
        )


@pytest.mark.parametrize("d", [2, 3])
def test_the_taut_kernel_and_its_python_twin_give_the_same_bits(d: int) -> None:
    """``route.taut`` runs the compiled kernel once it is ready, the twin before."""
    ready(wait=True)
    rng = np.random.default_rng(30 + d)
    for _ in range(10):
        n, p = int(rng.integers(1, 6)), int(rng.integers(2, 60))
        grid = float(rng.choice([1.0, 0.125, 1e-3]))
        mapped = np.cumsum(rng.normal(0, 0.6 * grid, (n, p, d)), axis=1)
        path, _ = route_module.route(candidate_cloud(mapped, 1.5 * grid, grid), mapped[:, 0])
        lo, hi = path - grid / 2, path + grid / 2
        start = np.ascontiguousarray(path[:, 0])
        lengths = rng.integers(1, p + 1, n).astype(np.int64)
        np.testing.assert_array_equal(
            kernels.taut_kernel(lo, hi, start, lengths),
            kernels.python_twin().taut_kernel(lo, hi, start, lengths),
        )


@pytest.mark.parametrize("d", [2, 3])
def test_the_python_twin_of_the_kernels_gives_the_same_bits(d: int) -> None:
    """While numba compiles, plans run the kernels as plain Python: they must not differ."""
    rng = np.random.default_rng(20 + d)
    unit = 1.0 if d == 2 else 1e-3
    items = [problem(rng, d, 2, int(rng.integers(2, 25)), int(rng.integers(d + 1, 9)), unit)]
    items += [problem(rng, d, 2, int(rng.integers(2, 25)), d + 1, unit) for _ in range(3)]
    n, P, K = len(items), max(len(i[0]) for i in items), max(len(i[1]) for i in items)
    paths, src, dst = np.zeros((n, P, 2, d)), np.zeros((n, K, d)), np.zeros((n, K, d))
    lengths = np.array([len(i[0]) for i in items])
    counts = np.array([len(i[1]) for i in items])
    for b, (path, points, task) in enumerate(items):
        paths[b, : len(path)], src[b, : len(points)], dst[b, : len(points)] = path, points, task
    shifts = rng.normal(0, unit, (1, P, 2, d))  # per marker
    shift_of = np.array([-1, 0, -1, 0])
    starts = np.full((n, 2, d), np.nan)
    starts[2, 1] = items[2][2][0]
    shared = np.array([0, 1, 1, 2])  # items 1 and 2: one template, two tasks
    paths[2], src[2], lengths[2], counts[2] = paths[1], src[1], lengths[1], counts[1]
    for lam, linear, blend, template_of in (
        (0.0, False, None, None),
        (0.3, True, None, None),
        (0.0, False, np.ones(n, np.int64), shared),
    ):
        args = (paths, lengths, src, dst, counts, shifts, shift_of, starts, lam, linear)
        options = dict(blend_of=blend, template_of=template_of)
        quick = fast.solve(*args, 2 * unit, unit, **options)
        slow = fast.solve(*args, 2 * unit, unit, compiled=False, **options)
        assert quick["ok"].all()
        for name in fast.FIELDS:
            np.testing.assert_array_equal(quick[name], slow[name], err_msg=name)


def _batch_of(n: int) -> tuple[list, list, list]:
    rng = np.random.default_rng(30)
    items = [problem(rng, 2, 1, int(rng.integers(60, 90)), 8, 1.0) for _ in range(n)]
    return tuple(list(x) for x in zip(*items, strict=True))


def test_two_threads_give_the_bits_of_one(monkeypatch) -> None:
    """A large batch runs on two threads (split by work), its plans made while the second thread
    still plans: they are those of one thread, and of the numpy path (every field, the types of
    the costs too), also for the degenerate items the core leaves in either part."""
    paths, points, tasks = _batch_of(60)
    line = np.outer(np.linspace(0, 1, 8), [1.0, 2.0]) * 50  # collinear: left to numpy
    for i in (3, 50):
        points[i], tasks[i] = line, line + 1.0
    # a fifth of the thresholds, for a fifth of 300 items: the same five ranges (20, 13, 11,
    # 11 and 5 items; 300 items take 100, 66, 56, 56, 22), the numpy path's oracle 5x cheaper
    monkeypatch.setattr(fast, "_SPLIT_STEPS", fast._SPLIT_STEPS // 5)
    monkeypatch.setattr(fast, "_CHUNK_STEPS", fast._CHUNK_STEPS // 5)
    steps = 60 * max(map(len, paths))
    assert steps >= fast._SPLIT_STEPS  # the split is taken here
    monkeypatch.setattr(fast, "_cores", lambda: 2)  # also on a one-core machine
    threads = []
    start = fast.threading.Thread.start
    monkeypatch.setattr(
        fast.threading.Thread, "start", lambda self: threads.append(self) or start(self)
    )
    two, slow, spy = both(monkeypatch, lambda: imitate_batch(paths, points, tasks))
    assert len(threads) == 1 and not threads[0].is_alive()  # joined before returning
    assert spy.left == 2 and spy.planned == 58
    monkeypatch.setattr(fast, "_SPLIT_STEPS", 10**12)
    one = imitate_batch(paths, points, tasks)
    assert len(threads) == 1
    for a, b, c in zip(two, one, slow, strict=True):
        np.testing.assert_array_equal(a.path, b.path)
        np.testing.assert_array_equal(a.mapped, b.mapped)
        np.testing.assert_array_equal(a.routes[0], b.routes[0])
        assert a.cost == b.cost and a.bending_energy == b.bending_energy
        assert type(a.cost) is type(c.cost)
        assert_same(a, c)


def test_a_forked_worker_plans_on_two_threads_as_its_parent(monkeypatch) -> None:
    """``evaluate`` forks workers: a child forked after the parent planned on two threads plans
    the same batch on two threads itself, with the same bits."""
    import multiprocessing

    monkeypatch.setattr(fast, "_cores", lambda: 2)
    monkeypatch.setattr(fast, "_SPLIT_STEPS", fast._SPLIT_STEPS // 5)  # as above, inherited
    monkeypatch.setattr(fast, "_CHUNK_STEPS", fast._CHUNK_STEPS // 5)
    paths, points, tasks = _batch_of(60)
    mine = np.array([p.path for p in imitate_batch(paths, points, tasks)], dtype=object)
    with multiprocessing.get_context("fork").Pool(1) as pool:
        theirs = pool.apply(_plan_paths, (paths, points, tasks), {})
    assert len(theirs) == len(mine)
    for a, b in zip(mine, theirs, strict=True):
        np.testing.assert_array_equal(a, b)


def _plan_paths(paths, points, tasks) -> list[np.ndarray]:
    started = []
    start = fast.threading.Thread.start
    fast.threading.Thread.start = lambda self: started.append(self) or start(self)
    plans = imitate_batch(paths, points, tasks)
    assert len(started) == 1  # the child split the batch too
    return [p.path for p in plans]


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("displacement", ["warp", "blend", "scaled", "auto"])
def test_items_sharing_a_template_give_the_bits_of_copies(monkeypatch, d, displacement) -> None:
    """A batch whose items share template arrays (as a study's row does) does the template's
    work once per run of equal items: the plans are bit for bit those of a batch of copies, and
    equal the numpy path's. Runs interleave (A A B A B B), a template is degenerate, and items
    have 1 or 3 markers."""
    rng = np.random.default_rng(40 + d)
    unit = 1.0 if d == 2 else 1e-3
    for m in (1, 3):
        a = problem(rng, d, m, 45, 7, unit)
        b = problem(rng, d, m, 30, d + 2, unit)
        line = np.outer(np.linspace(0, 1, d + 2), np.arange(1, d + 1)) * 100 * unit  # collinear
        templates = [a, a, b, a, b, b, (a[0], line, line), (a[0], line, line), a]
        tasks = [problem(rng, d, m, 5, len(t[1]), unit)[2] for t in templates]
        options = dict(displacement=displacement, radius=2 * unit, grid=unit)
        shared = imitate_batch(
            [t[0] for t in templates], [t[1] for t in templates], tasks, **options
        )
        copies = imitate_batch(
            [t[0].copy() for t in templates], [t[1].copy() for t in templates], tasks, **options
        )
        for x, y in zip(shared, copies, strict=True):
            np.testing.assert_array_equal(x.path, y.path)
            np.testing.assert_array_equal(x.mapped, y.mapped)
            np.testing.assert_array_equal(x.cost, y.cost)
            assert x.bending_energy == y.bending_energy and x.warnings == y.warnings
            for name in ("centre", "control", "weights", "affine"):
                np.testing.assert_array_equal(getattr(x.warp, name), getattr(y.warp, name))
        quick, slow, _ = both(
            monkeypatch,
            lambda templates=templates, tasks=tasks, options=options: imitate_batch(
                [t[0] for t in templates], [t[1] for t in templates], tasks, **options
            ),
        )
        for x, y in zip(quick, slow, strict=True):
            assert_same(x, y)


def rigid_task(rng: np.random.Generator, points: np.ndarray, d: int, unit: float) -> np.ndarray:
    """The task of ``points`` (start first) whose other points moved as one rigid body (a turn
    and a shift) while the start moved on its own: the case ``displacement="auto"`` scales."""
    angle = rng.uniform(-0.5, 0.5)
    turn = np.eye(d)
    turn[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    task = points @ turn.T + rng.uniform(-15, 15, d) * unit
    task[0] = points[0] + rng.uniform(-25, 25, d) * unit
    return task


@pytest.mark.parametrize("d", [2, 3])
def test_auto_batches_of_rigid_and_feature_tasks_equal_the_numpy_path_and_their_models(
    monkeypatch, d: int
) -> None:
    """``displacement="auto"``: in one batch, items whose control points beyond the start moved
    rigidly are planned as "scaled" (with a waypoint: anchored at it) and the others as
    "blend", on the compiled core as on the numpy path (its oracle), with and without a
    waypoint."""
    rng = np.random.default_rng(70 + d)
    unit = 1.0 if d == 2 else 1e-3
    items = []
    for n in range(8):
        path, points, task = problem(rng, d, 1, int(rng.integers(20, 50)), d + 3, unit)
        if n % 2:
            task = rigid_task(rng, points, d, unit)
        items.append((path, points, task))
    paths, points, tasks = zip(*items, strict=True)
    options = dict(radius=2 * unit, grid=unit)
    for waypoints in (None, [tasks[b][1] * 0.5 + tasks[b][0] * 0.5 for b in range(8)]):
        wp = {} if waypoints is None else dict(
            waypoints=[w[None] for w in waypoints], waypoint_tolerance=3 * unit
        )  # fmt: skip

        def run(model, wp=wp):
            return imitate_batch(paths, points, tasks, displacement=model, **wp, **options)

        quick, slow, _ = both(monkeypatch, lambda: run("auto"))
        for x, y in zip(quick, slow, strict=True):
            assert_same(x, y)
        scaled, blend = run("scaled"), run("blend")
        for n, plan in enumerate(quick):
            if n % 2 and waypoints is not None:  # anchored: through the waypoint, not "scaled"
                assert plan.waypoints_met.all()
                assert not np.allclose(plan.mapped, scaled[n].mapped)
                continue
            model = scaled[n] if n % 2 else blend[n]
            np.testing.assert_allclose(plan.mapped, model.mapped, rtol=0, atol=1e-9)
            np.testing.assert_allclose(plan.path, model.path, rtol=0, atol=1e-9)
            single = imitate(paths[n], points[n], tasks[n], **options, **(
                {} if waypoints is None else dict(
                    waypoints=waypoints[n][None], waypoint_tolerance=3 * unit
                )
            ))  # fmt: skip
            np.testing.assert_allclose(single.path, plan.path, rtol=0, atol=1e-9)
        assert not np.allclose(scaled[1].mapped, blend[1].mapped)  # the models differ there
