"""Candidate clouds and the minimum-energy route: brute force, greedy vs exact, layouts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tpi_logs.errors import TpiError
from tpi_logs.imitation import candidate_cloud
from tpi_logs.imitation.route import route, taut

SETTINGS = settings(max_examples=30, deadline=None)


def energy(path: np.ndarray) -> float:
    return float((np.diff(path, axis=0) ** 2).sum())


def brute_force(cloud, start: np.ndarray) -> float:
    """Minimum of eq (9) over every choice of one candidate per step (route 0 of the cloud)."""
    points, valid = cloud.points()[0], cloud.valid[0]
    choices = [points[step][valid[step]] for step in range(1, len(points))]
    return min(energy(np.array([start, *combo])) for combo in itertools.product(*choices))


@st.composite
def tiny_problem(draw):
    d = draw(st.sampled_from([2, 3]))
    p = draw(st.integers(2, 4 if d == 2 else 3))
    seed = draw(st.integers(0, 10**6))
    grid = draw(st.sampled_from([1.0, 0.5, 1e-3]))
    radius = grid * draw(st.floats(0.3, 1.8))
    rng = np.random.default_rng(seed)
    mapped = np.cumsum(rng.normal(0, 2 * grid, (1, p, d)), axis=1) + rng.uniform(0, 5 * grid, d)
    return candidate_cloud(mapped, radius, grid), mapped[:, 0]


@SETTINGS
@given(problem=tiny_problem())
def test_dp_equals_brute_force_and_single_pass_is_never_better(problem) -> None:
    cloud, start = problem
    g2 = cloud.grid**2
    path, cost = route(cloud, start)
    _, greedy = route(cloud, start, method="single-pass")
    assert cost[0] == pytest.approx(brute_force(cloud, start[0]), abs=1e-5 * g2)
    assert energy(path[0]) == pytest.approx(cost[0], abs=1e-5 * g2)
    assert greedy[0] >= cost[0] - 1e-9 * g2
    np.testing.assert_array_equal(path[0, 0], start[0])


def test_every_routed_point_is_a_candidate_within_the_radius() -> None:
    rng = np.random.default_rng(1)
    mapped = np.cumsum(rng.normal(0, 1.5, (5, 30, 2)), axis=1) + 100
    cloud = candidate_cloud(mapped, radius=2.0, grid=1.0)
    path, _ = route(cloud, mapped[:, 0])
    gap = np.linalg.norm(path[:, 1:] - mapped[:, 1:], axis=-1)
    assert gap.max() <= 2.0 + 1e-9
    np.testing.assert_array_equal(path[:, 1:], np.round(path[:, 1:]))  # on the 1 px grid


def test_cloud_holds_exactly_the_grid_points_within_the_radius() -> None:
    rng = np.random.default_rng(2)
    mapped = rng.uniform(0, 50, (40, 2))
    cloud = candidate_cloud(mapped, radius=2.0, grid=1.0)
    grid = np.stack(np.meshgrid(np.arange(-5, 60), np.arange(-5, 60), indexing="ij"), -1)
    grid = grid.reshape(-1, 2).astype(float)
    for i in range(len(mapped)):
        inside = np.linalg.norm(grid - mapped[i], axis=1) <= 2.0
        ours = cloud.points()[i][cloud.valid[i]]
        assert {tuple(q) for q in ours} == {tuple(q) for q in grid[inside]}
    assert cloud.counts().min() >= 9 and cloud.counts().max() <= 16


def test_a_radius_below_half_a_step_keeps_the_nearest_grid_point() -> None:
    cloud = candidate_cloud(np.array([[3.4, 7.6]]), radius=0.1, grid=1.0)
    np.testing.assert_array_equal(cloud.points()[0][cloud.valid[0]], [[3.0, 8.0]])


def test_greedy_single_pass_can_be_strictly_worse_than_the_dp() -> None:
    rng = np.random.default_rng(7)
    mapped = np.cumsum(rng.normal(0, 1.0, (200, 12, 2)), axis=1)
    cloud = candidate_cloud(mapped, radius=2.0, grid=1.0)
    _, exact = route(cloud, mapped[:, 0])
    _, greedy = route(cloud, mapped[:, 0], method="single-pass")
    assert (greedy >= exact - 1e-9).all()
    assert (greedy > exact + 1e-6).mean() > 0.5


def reference_dp(cloud, start: np.ndarray) -> tuple[np.ndarray, float]:
    """Plain Viterbi over route 0's candidates in Fortran order of the box offsets, exact costs
    in grid units, first minimum on ties: the rule the compiled kernel documents."""
    order = np.lexsort(cloud.offsets.T)
    cells = [
        cloud.base[0, s] + cloud.offsets[order][cloud.valid[0, s, order]]
        for s in range(1, cloud.base.shape[1])
    ]
    sq = np.round(((cells[0] - start / cloud.grid) ** 2).sum(1) * 2.0**20) / 2.0**20
    back = []
    for prev, here in itertools.pairwise(cells):
        total = sq[:, None] + ((here[None] - prev[:, None]) ** 2).sum(-1)  # (prev, here)
        back.append(total.argmin(0))
        sq = total.min(0)
    cur = int(sq.argmin())
    cost = float(sq[cur])
    chosen = [cur]
    for arg in reversed(back):
        cur = int(arg[cur])
        chosen.append(cur)
    points = [step[j] for step, j in zip(cells, reversed(chosen), strict=True)]
    return np.vstack([start, cloud.grid * np.array(points)]), cost * cloud.grid**2


@pytest.mark.parametrize("d", [2, 3])
def test_batched_routes_equal_a_plain_viterbi_and_their_unbatched_selves(d: int) -> None:
    rng = np.random.default_rng(d)
    mapped = np.cumsum(rng.normal(0, 1.5, (60, 25, d)), axis=1)
    cloud = candidate_cloud(mapped, radius=1.7, grid=0.7)
    lengths = rng.integers(2, 26, len(mapped))
    path, cost = route(cloud, mapped[:, 0], lengths=lengths)
    for n in range(len(mapped)):
        p = lengths[n]
        alone = candidate_cloud(mapped[n : n + 1, :p], radius=1.7, grid=0.7)
        ref_path, ref_cost = reference_dp(alone, mapped[n, 0])
        np.testing.assert_array_equal(path[n, :p], ref_path)
        assert cost[n] == ref_cost
        one_path, one_cost = route(alone, mapped[n : n + 1, 0])
        np.testing.assert_array_equal(path[n, :p], one_path[0])
        assert cost[n] == one_cost[0]


def test_padded_routes_equal_their_unpadded_selves() -> None:
    rng = np.random.default_rng(3)
    mapped = np.cumsum(rng.normal(0, 1.5, (4, 20, 2)), axis=1)
    lengths = np.array([20, 7, 2, 13])
    padded, cost = route(candidate_cloud(mapped), mapped[:, 0], lengths=lengths)
    for i, p in enumerate(lengths):
        alone, alone_cost = route(candidate_cloud(mapped[i : i + 1, :p]), mapped[i : i + 1, 0])
        np.testing.assert_array_equal(padded[i, :p], alone[0])
        assert cost[i] == alone_cost[0]
        np.testing.assert_array_equal(
            padded[i, p:], np.broadcast_to(alone[0, -1], padded[i, p:].shape)
        )


def test_bad_arguments_are_clear_errors() -> None:
    with pytest.raises(TpiError, match="method must be one of"):
        route(candidate_cloud(np.zeros((1, 3, 2))), np.zeros((1, 2)), method="fast")
    with pytest.raises(TpiError, match=r"^grid 0\.0: must be a positive"):
        candidate_cloud(np.zeros((3, 2)), radius=1.0, grid=0.0)
    with pytest.raises(TpiError, match="NaN"):
        candidate_cloud(np.full((3, 2), np.nan))


@pytest.mark.parametrize("jump", [0.0, 1e5])
def test_the_numpy_dp_equals_the_kernel_in_both_of_its_forms(jump: float) -> None:
    """``_dp_numpy`` sums |a|² - 2a·b + |b|² where every term is surely exact, else (a path
    step of 1e5 grid units) the differences: both give the kernel's costs and cells."""
    from tpi_logs.imitation import kernels
    from tpi_logs.imitation import route as route_module

    rng = np.random.default_rng(31)
    for d in (2, 3):
        mapped = np.cumsum(rng.normal(0, 1.2, (3, 30, d)), axis=1) + 5e3
        mapped[:, 15:] += jump
        cloud = candidate_cloud(mapped, 2.2, 1.0)
        base, valid = np.ascontiguousarray(cloud.base), np.ascontiguousarray(cloud.valid)
        start, offsets = np.ascontiguousarray(mapped[:, 0]), cloud.offsets
        lengths = np.array([30, 22, 9], np.int64)
        first = kernels.first_costs(base, start, 1.0, offsets)
        order = route_module._fortran(cloud.half, d)
        cost, cells = kernels.dp_kernel(first, base, valid, offsets, order, lengths)
        twin = route_module._dp_numpy(first, base, valid, offsets, order, lengths)
        np.testing.assert_array_equal(cost, twin[0])
        np.testing.assert_array_equal(cells, twin[1])


def box_minimum(lo: np.ndarray, hi: np.ndarray, x0: float) -> np.ndarray:
    """min Σ (x_{l+1} - x_l)² with x_0 = x0 and lo <= x <= hi after it, by scipy's bounded
    least squares (the oracle of ``taut``)."""
    from scipy.optimize import lsq_linear

    q = len(lo) - 1
    steps = np.eye(q) - np.eye(q, k=-1)  # row l: x_{l+1} - x_l; row 0: x_1 - x0
    rhs = np.zeros(q)
    rhs[0] = x0
    fit = lsq_linear(steps, rhs, bounds=(lo[1:], hi[1:]), method="bvls", tol=1e-14)
    return np.concatenate([[x0], fit.x])


@SETTINGS
@given(seed=st.integers(0, 10**6), p=st.integers(2, 60), d=st.sampled_from([2, 3]))
def test_taut_is_the_minimum_energy_path_through_the_routes_cells(seed, p, d) -> None:
    rng = np.random.default_rng(seed)
    grid = float(rng.choice([1.0, 0.125]))
    slow = np.cumsum(rng.normal(0, 0.4 * grid, (2, p, d)), axis=1) + 7 * grid  # < a cell a step
    cloud = candidate_cloud(slow, radius=1.5 * grid, grid=grid)
    lengths = np.array([p, max(2, p // 2)])
    path, cost = route(cloud, slow[:, 0], lengths=lengths)
    tight = taut(path, grid, lengths)
    for n, q in enumerate(lengths):
        np.testing.assert_array_equal(tight[n, 0], path[n, 0])
        assert np.abs(tight[n, 1:q] - path[n, 1:q]).max() <= grid / 2 * (1 + 1e-12)
        assert energy(tight[n, :q]) <= cost[n] + 1e-9 * grid**2
        for a in range(d):
            half = grid / 2
            oracle = box_minimum(path[n, :q, a] - half, path[n, :q, a] + half, path[n, 0, a])
            assert energy(tight[n, :q, a, None]) == pytest.approx(
                energy(oracle[:, None]), rel=1e-9, abs=1e-12 * grid**2
            )
            np.testing.assert_allclose(tight[n, :q, a], oracle, atol=1e-6 * grid)
        pad = tight[n, q:]
        np.testing.assert_array_equal(pad, np.broadcast_to(tight[n, q - 1], pad.shape))


def test_taut_removes_the_lattice_staircase_of_a_slow_line() -> None:
    # a straight line at 0.3 cells a step, off the lattice's axes and diagonals: the route
    # repeats cells and jumps a cell at a time (a staircase: longer, its steps 0 or a cell), the
    # taut path through the same cells is the line again (as long, even steps)
    mapped = (np.arange(200)[:, None] * 0.3 * np.array([1.0, 0.37]) + 0.2)[None]
    cloud = candidate_cloud(mapped, radius=0.6, grid=1.0)
    path, _ = route(cloud, mapped[:, 0])
    tight = taut(path, 1.0)
    length = lambda x: float(np.linalg.norm(np.diff(x, axis=0), axis=1).sum())  # noqa: E731
    spread = lambda x: float(np.linalg.norm(np.diff(x[1:], axis=0), axis=1).std())  # noqa: E731
    straight = length(mapped[0])
    assert length(path[0]) > 1.2 * straight and spread(path[0]) > 0.4
    assert length(tight[0]) == pytest.approx(straight, rel=0.02) and spread(tight[0]) < 0.05
    assert np.linalg.norm(tight[0] - mapped[0], axis=1).max() < 0.6 + np.sqrt(0.5)
