"""``imitate`` end to end: self-mapping, affine tasks, markers, batch = loop, IPA, obstacles."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tpi_logs import Obstacle, Plan, Waypoint, imitate
from tpi_logs.errors import InvalidArgumentError, TpiError
from tpi_logs.imitation import imitate_batch
from tpi_logs.imitation.adjust import spread_shift
from tpi_logs.imitation.displacement import (
    anchored_correction,
    blend_correction,
    rigid_beyond_start,
    rigid_beyond_start_batch,
    straight_width,
)
from tpi_logs.imitation.warp import fit_warp

SETTINGS = settings(max_examples=25, deadline=None)
SHIFT_2D = np.array([10.0, -5.0])
SHIFT_3D = np.array([0.01, 0.0, 0.02])


def template_case(seed: int, p: int = 60, k: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """A reaching-like 2-D path (px) and k control points: its start, its end and scene points."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, p)
    bow = rng.uniform(-60, 60)
    start, goal = rng.uniform(20, 100, 2), rng.uniform(200, 300, 2)
    path = start + np.outer(t, goal - start) + np.outer(np.sin(np.pi * t), [bow, -bow / 2])
    scene = rng.uniform(0, 320, (k - 2, 2))
    return path, np.vstack([path[0], path[-1], scene])


def affine(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    angle = rng.uniform(-0.6, 0.6)
    c, s = np.cos(angle), np.sin(angle)
    A = np.array([[c, -s], [s, c]]) @ np.diag(rng.uniform(0.8, 1.25, 2))
    return A, rng.uniform(-30, 30, 2)


@SETTINGS
@given(seed=st.integers(0, 10**6), radius=st.sampled_from([1.0, 2.0, 3.0]))
def test_identical_control_points_reproduce_the_template_within_the_radius(
    seed: int, radius: float
) -> None:
    path, points = template_case(seed)
    plan = imitate(path, points, points, radius=radius)
    assert plan.path.shape == path.shape
    np.testing.assert_allclose(plan.mapped, path, atol=1e-8)
    assert np.linalg.norm(plan.lattice - path, axis=1).max() <= radius + 1e-9
    # the taut path: within the grid points' cells (half a step per axis) and its end nearest
    assert np.linalg.norm(plan.path - path, axis=1).max() <= radius + np.sqrt(0.5) + 1e-9
    assert np.linalg.norm(plan.path[-1] - path[-1]) <= np.linalg.norm(plan.lattice[-1] - path[-1])
    np.testing.assert_array_equal(plan.path[0], plan.mapped[0])
    assert plan.bending_energy < 1e-9 and plan.converged and plan.ipa_iterations == 0


@SETTINGS
@given(seed=st.integers(0, 10**6))
def test_affine_task_gives_the_affine_image_of_the_template_path(seed: int) -> None:
    path, points = template_case(seed)
    A, t = affine(seed + 1)
    plan = imitate(path, points, points @ A.T + t, displacement="warp")
    expected = path @ A.T + t
    np.testing.assert_allclose(plan.mapped, expected, atol=1e-7)
    assert np.linalg.norm(plan.lattice - expected, axis=1).max() <= 2.0 + 1e-7
    assert plan.cost == pytest.approx(float((np.diff(plan.path, axis=0) ** 2).sum()), abs=1e-4)


@SETTINGS
@given(seed=st.integers(0, 10**6))
def test_lambda_zero_maps_every_control_point_exactly(seed: int) -> None:
    path, points = template_case(seed)
    task = points + np.random.default_rng(seed).normal(0, 8, points.shape)
    plan = imitate(path, points, task)
    assume(plan.warp.kind == "tps")
    np.testing.assert_allclose(plan.warp.apply(points), task, atol=1e-7)
    np.testing.assert_allclose(plan.path[0], task[0], atol=1e-7)  # the start pair is pinned


def test_route_starts_at_the_given_start() -> None:
    path, points = template_case(1)
    plan = imitate(path, points, points + 4.0, start=np.array([30.25, 40.5]))
    np.testing.assert_array_equal(plan.path[0], [30.25, 40.5])


def test_a_marker_with_an_unknown_start_takes_its_warped_start() -> None:
    """A marker hidden at rest has a NaN start row: it starts where the warp puts it."""
    path, points = template_case(4)
    markers = np.stack([path + np.array([0, -40]), path], axis=1)  # (p, 2, 2)
    given = np.array([[np.nan, np.nan], [33.5, 41.0]])
    plan = imitate(markers, points, points + 4.0, start=given)
    default = imitate(markers, points, points + 4.0)
    np.testing.assert_array_equal(plan.path[0, 1], [33.5, 41.0])
    np.testing.assert_array_equal(plan.path[:, 0], default.path[:, 0])
    with pytest.raises(TpiError, match="only some coordinates NaN"):
        imitate(markers, points, points, start=np.array([[np.nan, 1.0], [33.5, 41.0]]))


def test_each_marker_is_routed_as_if_alone() -> None:
    path, points = template_case(2)
    markers = np.stack(
        [path + np.array([0, -40]), path + np.array([0, -20]), path], axis=1
    )  # (p, 3, 2)
    A, t = affine(3)
    plan = imitate(markers, points, points @ A.T + t)
    assert plan.path.shape == markers.shape and plan.cost.shape == (3,)
    assert plan.cloud.base.shape == markers.shape
    for j in range(3):
        alone = imitate(markers[:, j], points, points @ A.T + t)
        np.testing.assert_array_equal(plan.path[:, j], alone.path)
        assert plan.cost[j] == alone.cost


def test_batch_equals_looping_imitate() -> None:
    rng = np.random.default_rng(4)
    cases = []
    for i in range(12):
        p, k = int(rng.integers(20, 70)), int(rng.integers(3, 9))
        path, points = template_case(100 + i, p=p, k=k)
        task = points + rng.normal(0, 10, points.shape)
        wps = [Waypoint(path[p // 2] + [15.0, 10.0], 2.5)] if i % 3 == 0 else None
        obs = [Obstacle(task[0] * 0.5 + task[1] * 0.5, 8.0, 2.0)] if i % 4 == 1 else None
        cases.append((path, points, task, wps, obs))
    batch = imitate_batch(
        [c[0] for c in cases],
        [c[1] for c in cases],
        [c[2] for c in cases],
        waypoints=[c[3] for c in cases],
        obstacles=[c[4] for c in cases],
    )
    for (path, points, task, wps, obs), plan in zip(cases, batch, strict=True):
        alone = imitate(path, points, task, waypoints=wps, obstacles=obs)
        np.testing.assert_allclose(plan.path, alone.path, atol=1e-9)
        np.testing.assert_allclose(plan.mapped, alone.mapped, atol=1e-9)
        assert plan.ipa_iterations == alone.ipa_iterations
        assert plan.converged == alone.converged
        assert plan.bending_energy == pytest.approx(alone.bending_energy, rel=1e-9, abs=1e-12)


@SETTINGS
@given(
    seed=st.integers(0, 10**6),
    shift=st.floats(10.0, 40.0),
    where=st.floats(0.2, 0.8),
    adjust=st.sampled_from(["spread", "pair"]),
)
def test_ipa_meets_a_reachable_waypoint_within_tolerance(
    seed: int, shift: float, where: float, adjust: str
) -> None:
    path, points = template_case(seed)
    A, t = affine(seed)
    step = int(where * (len(path) - 1))
    normal = np.array([-1.0, 1.0]) / np.sqrt(2.0)
    waypoint = Waypoint(path[step] @ A.T + t + shift * normal, tolerance=2.5)
    plan = imitate(path, points, points @ A.T + t, waypoints=[waypoint], adjust=adjust)
    assert plan.converged and plan.waypoints_met.tolist() == [True]
    assert np.linalg.norm(plan.path - waypoint.position, axis=1).min() <= 2.5
    plain = imitate(path, points, points @ A.T + t)
    missed = np.linalg.norm(plain.path - waypoint.position, axis=1).min() > 2.5
    assert (plan.ipa_iterations >= 1) == missed and plan.ipa_iterations <= 10
    if adjust == "pair":  # one control pair per re-warp
        assert len(plan.control_source) == len(points) + plan.ipa_iterations
        return
    # spread: the warp is untouched; the warped path moves by one smooth bump, 0 at both ends,
    # growing up to the waypoint's step and shrinking after it, all along one direction
    assert len(plan.control_source) == len(points)
    bump = plan.mapped - plain.mapped
    size = np.linalg.norm(bump, axis=1)
    np.testing.assert_allclose(bump[[0, -1]], 0.0, atol=1e-9)
    top = int(np.argmax(size))
    assert (np.diff(size[: top + 1]) >= -1e-9).all() and (np.diff(size[top:]) <= 1e-9).all()
    if missed:
        direction = bump[top] / size[top]
        np.testing.assert_allclose(bump, np.outer(bump @ direction, direction), atol=1e-9)


def test_spread_shift_meets_its_knots_with_zero_slope() -> None:
    shifts = {20: np.array([3.0, -1.0]), 55: np.array([-2.0, 4.0])}
    out = spread_shift(80, shifts)
    np.testing.assert_array_equal(out[[0, 79]], 0.0)
    for step, value in shifts.items():
        np.testing.assert_allclose(out[step], value)
        slope = (out[step + 1] - out[step - 1]) / 2  # central difference at the knot
        assert np.abs(slope).max() < 0.01 * np.abs(value).max()
    jumps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert jumps.max() < 0.25 * np.linalg.norm(shifts[20] - shifts[55])  # no kink, no jump


@pytest.mark.parametrize("adjust", ["pair", "spread", "neighbourhood"])
def test_waypoints_and_obstacles_as_arrays_equal_the_objects(adjust: str) -> None:
    path, points = template_case(12)
    A, t = affine(12)
    task = points @ A.T + t
    wp = path[[20, 40]] @ A.T + t + np.array([[12.0, -9.0], [-8.0, 10.0]])
    ob = np.array([[*(path[30] @ A.T + t + 1.0), 6.0]])
    objects = imitate(
        path,
        points,
        task,
        waypoints=[Waypoint(w, 2.5) for w in wp],
        obstacles=[Obstacle(o[:2], o[2]) for o in ob],
        adjust=adjust,
    )
    arrays = imitate(
        path, points, task, waypoints=wp, waypoint_tolerance=2.5, obstacles=ob, adjust=adjust
    )
    np.testing.assert_array_equal(arrays.path, objects.path)
    assert arrays.converged and arrays.waypoints_met.tolist() == [True, True]
    assert np.linalg.norm(arrays.path[:, None] - wp, axis=2).min(0).max() <= 2.5
    assert np.linalg.norm(arrays.path[1:] - ob[0, :2], axis=1).min() >= 6.0
    loose = imitate(path, points, task, waypoints=wp, waypoint_tolerance=40.0)
    assert loose.ipa_iterations == 0  # a tolerance this wide is met by the plain plan


def test_spread_meets_a_tolerance_tighter_than_the_cloud_radius() -> None:
    # a pair maps the step onto the waypoint, but its route may sit up to ρ = 2 px away and the
    # step cannot be paired twice; spread accumulates the remaining miss until it is met
    path, points = template_case(12)
    A, t = affine(12)
    task = points @ A.T + t
    wp = path[[20, 40]] @ A.T + t + np.array([[12.0, -9.0], [-8.0, 10.0]])
    pair = imitate(path, points, task, waypoints=wp, waypoint_tolerance=1.0, adjust="pair")
    spread = imitate(path, points, task, waypoints=wp, waypoint_tolerance=1.0, adjust="spread")
    assert not pair.converged and "no new control pair" in pair.warnings[-1]
    assert spread.converged
    assert np.linalg.norm(spread.path[:, None] - wp, axis=2).min(0).max() <= 1.0


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"waypoints": np.zeros((2, 3))}, r"waypoints: expected \(n, 2\) positions"),
        ({"waypoints": np.array([[1.0, np.nan]])}, "waypoints: contains NaN"),
        ({"waypoints": np.zeros(2)}, r"waypoints: .*shape \(2,\)"),
        ({"waypoints": np.zeros((1, 2)), "waypoint_tolerance": -1.0}, "waypoint_tolerance"),
        ({"obstacles": np.zeros((1, 2))}, r"obstacles: expected \(n, 3\) centre and radius"),
        ({"obstacles": np.array([[1.0, 2.0, -3.0]])}, "obstacles: a radius"),
        ({"obstacles": np.array([[1.0, np.inf, 3.0]])}, "obstacles: contains NaN or inf"),
        ({"obstacles": [Obstacle(np.zeros(2), np.nan)]}, r"obstacles\[0\]"),
        ({"waypoints": [Waypoint(np.zeros(2)), "here"]}, r"waypoints\[1\]: expected a Waypoint"),
        ({"kernel": "gaussian"}, "kernel must be one of"),
        ({"adjust": "bend"}, "adjust must be one of"),
        ({"displacement": "affine"}, "displacement must be one of"),
    ],
)
def test_bad_constraints_and_options_name_the_argument(options: dict, message: str) -> None:
    path, points = template_case(13)
    with pytest.raises(InvalidArgumentError, match=message) as info:
        imitate(path, points, points, **options)
    assert isinstance(info.value, TpiError) and isinstance(info.value, ValueError)


@pytest.mark.parametrize("kernel", ["thin_plate_spline", "linear"])
def test_each_kernel_maps_the_control_points_and_keeps_affine_tasks_affine(kernel: str) -> None:
    path, points = template_case(14)
    A, t = affine(14)
    plan = imitate(path, points, points @ A.T + t, kernel=kernel, displacement="warp")
    assert plan.warp.kernel == kernel
    np.testing.assert_allclose(plan.warp.apply(points), points @ A.T + t, atol=1e-7)
    np.testing.assert_allclose(plan.mapped, path @ A.T + t, atol=1e-7)
    bent = points.copy()
    bent[3] += 25.0
    kernels = ("thin_plate_spline", "linear")
    warps = [imitate(path, points, bent, kernel=k).warp for k in kernels]
    assert not np.allclose(warps[0].apply(path), warps[1].apply(path), atol=1e-3)


def test_ipa_reports_an_unreachable_waypoint() -> None:
    path, points = template_case(5)
    inside = path[30] + 5.0
    plan = imitate(
        path,
        points,
        points,
        waypoints=[Waypoint(inside, 1.0)],
        obstacles=[Obstacle(inside, radius=6.0, margin=1.0)],
    )
    assert not plan.converged
    assert not (plan.waypoints_met.all() and plan.obstacles_clear.all())
    assert any(w.startswith("IPA:") for w in plan.warnings)


def test_an_exhausted_iteration_cap_is_reported() -> None:
    path, points = template_case(6)
    plan = imitate(
        path, points, points, waypoints=[Waypoint(path[20] + 30.0, 2.0)], max_iterations=0
    )
    assert not plan.converged and plan.ipa_iterations == 0
    assert plan.waypoints_met.tolist() == [False]
    assert "iteration cap" in plan.warnings[-1]


@SETTINGS
@given(seed=st.integers(0, 10**6), where=st.floats(0.25, 0.75), radius=st.floats(4.0, 15.0))
def test_each_ipa_route_is_the_plan_capped_at_that_iteration(
    seed: int, where: float, radius: float
) -> None:
    """``Plan.routes`` holds the route after 0, 1, … re-warps: planning is deterministic, so the
    plan capped at ``max_iterations=i`` routes exactly the i-th recorded route."""
    path, points = template_case(seed)
    obstacle = Obstacle(path[int(where * (len(path) - 1))] + 1.0, radius=radius, margin=2.0)
    plan = imitate(path, points, points, obstacles=[obstacle], max_iterations=25)
    assert len(plan.routes) == plan.ipa_iterations + 1
    np.testing.assert_array_equal(plan.routes[-1], plan.path)
    for i, route in enumerate(plan.routes[:-1]):
        capped = imitate(path, points, points, obstacles=[obstacle], max_iterations=i)
        assert route.shape == path.shape
        np.testing.assert_array_equal(route, capped.path)


@SETTINGS
@given(seed=st.integers(0, 10**6), where=st.floats(0.25, 0.75), radius=st.floats(4.0, 15.0))
def test_obstacles_on_the_path_are_avoided(seed: int, where: float, radius: float) -> None:
    path, points = template_case(seed)
    centre = path[int(where * (len(path) - 1))] + 1.0
    obstacle = Obstacle(centre, radius=radius, margin=2.0)
    plan = imitate(path, points, points, obstacles=[obstacle], max_iterations=25)
    assert plan.converged and plan.obstacles_clear.tolist() == [True]
    assert np.linalg.norm(plan.path[1:] - centre, axis=1).min() >= radius + 2.0


def test_3d_paths_in_metres_on_a_millimetre_grid() -> None:
    rng = np.random.default_rng(8)
    t = np.linspace(0, 1, 120)[:, None]
    path = np.array([0.1, -0.05, 0.6]) + t * [0.2, 0.1, -0.1] + np.sin(np.pi * t) * [0, -0.05, 0]
    points = np.vstack([path[0], path[-1], rng.uniform(-0.2, 0.3, (4, 3)) + np.array([0, 0, 0.6])])
    plan = imitate(path, points, points + SHIFT_3D, radius=0.002, grid=0.001)
    expected = path + SHIFT_3D
    lattice = plan.lattice  # the route's grid points, within the radius of the warped path
    assert np.linalg.norm(lattice - expected, axis=1).max() <= 0.002 + 1e-12
    np.testing.assert_allclose(lattice[1:] / 0.001, np.round(lattice[1:] / 0.001), atol=1e-9)
    # the taut path stays in the cells of those grid points, its end the goal's nearest point
    assert np.abs(plan.path[1:] - lattice[1:]).max() <= 0.0005 + 1e-12
    end = np.clip(expected[-1], lattice[-1] - 0.0005, lattice[-1] + 0.0005)
    np.testing.assert_allclose(plan.path[-1], end, atol=1e-12)
    same = imitate(path, points, points + SHIFT_3D, radius=0.002, grid=0.001, refine="lattice")
    np.testing.assert_array_equal(same.path, lattice)


def test_degenerate_control_points_fall_back_with_a_warning() -> None:
    path, _ = template_case(9)
    plan = imitate(path, path[:1], path[:1] + SHIFT_2D)
    assert plan.warp.kind == "translation"
    assert any("translation" in w for w in plan.warnings)
    assert np.linalg.norm(plan.lattice - (path + SHIFT_2D), axis=1).max() <= 2.0
    assert isinstance(plan, Plan)


def test_bad_inputs_are_clear_errors() -> None:
    path, points = template_case(10)
    broken = path.copy()
    broken[5, 1] = np.nan
    with pytest.raises(TpiError, match="template path 0: contains NaN"):
        imitate(broken, points, points)
    with pytest.raises(TpiError, match="control points 0"):
        imitate(path, points, points[:-1])
    with pytest.raises(TpiError, match="route must be one of"):
        imitate(path, points, points, route="astar")
    with pytest.raises(TpiError, match="waypoint"):
        imitate(path, points, points, waypoints=[Waypoint(np.zeros(3), 1.0)])


def test_a_large_batch_routed_by_axis_passes_equals_single_plans() -> None:
    path, points = template_case(11)
    rng = np.random.default_rng(11)
    tasks = [points + rng.normal(0, 6, points.shape) for _ in range(300)]  # many: axis passes
    paths = [path[: 30 + i % 31] for i in range(300)]
    batch = imitate_batch(paths, [points] * 300, tasks)
    for i in (0, 17, 150, 299):
        alone = imitate(paths[i], points, tasks[i])  # one route: the c×c reduction per step
        np.testing.assert_array_equal(batch[i].path, alone.path)
        assert batch[i].cost == alone.cost


def loop_case() -> tuple[np.ndarray, np.ndarray]:
    """A path (px) that first moves away from its goal, 2.5 segment lengths (40 px) behind its
    start and 30 px to the side, then comes back to the goal; control points: start, goal and a
    rigid object at the goal."""
    t = np.linspace(0.0, 1.0, 120)[:, None]
    start, goal = np.array([100.0, 100.0]), np.array([140.0, 100.0])
    bulge = np.sin(np.pi * t)
    path = start + (t - 3.0 * bulge) * (goal - start) + bulge * np.array([0.0, 30.0])
    return path, np.vstack([start, goal, goal + 5.0 * np.eye(2)])


def test_blend_displacement_equals_the_warp_for_a_translation_and_on_the_segment() -> None:
    path, points = loop_case()
    moved = imitate(path, points, points + SHIFT_2D, displacement="blend")
    np.testing.assert_allclose(moved.mapped, path + SHIFT_2D, atol=1e-8)
    straight = np.linspace(points[0], points[1], 50)  # on the segment the gate weight is 1
    task = points + np.random.default_rng(3).normal(0, 4, points.shape)
    blend = imitate(straight, points, task, displacement="blend")
    warp = imitate(straight, points, task, displacement="warp")
    np.testing.assert_allclose(blend.mapped, warp.mapped, atol=1e-9)
    np.testing.assert_array_equal(blend.path, warp.path)


@pytest.mark.parametrize("offset", [[-10.0, 0.0], [0.0, 10.0], [6.0, -8.0]])
def test_blend_displacement_bounds_the_far_displacement_by_the_start_and_goal_ones(
    offset: list[float],
) -> None:
    # the start moves by 10 px, the goal stays: the spline's affine part extrapolates that
    # displacement along the loop behind the start; where the loop is more than two segment
    # lengths from the segment (gate weight <= e^-4) the blend moves it by at most ~10
    path, points = loop_case()
    task = points.copy()
    task[0] += offset
    warp = imitate(path, points, task, displacement="warp")
    blend = imitate(path, points, task, displacement="blend")
    warp_shift = np.linalg.norm(warp.mapped - path, axis=1)
    blend_shift = np.linalg.norm(blend.mapped - path, axis=1)
    along = np.clip((path - points[0]) @ [1.0, 0.0] / 40.0, 0.0, 1.0)[:, None]
    far = np.linalg.norm(path - points[0] - along * [40.0, 0.0], axis=1) > 2.0 * 40.0
    assert far.sum() > 10 and warp_shift[far].max() > 2.0 * 10.0
    assert (blend_shift[far] <= 10.0 + np.exp(-4.0) * warp_shift[far] + 1e-9).all()
    np.testing.assert_allclose(blend.mapped[[0, -1]], task[:2], atol=1e-8)  # ends are exact
    np.testing.assert_allclose(blend.path[0], task[0], atol=1e-8)
    # the start's displacement fades along the path (the goal's is 0)
    out = blend_shift[far]
    assert out[-1] < 0.5 * out[0] and out[0] <= 10.0 + 1e-9


@pytest.mark.parametrize("adjust", ["pair", "spread", "neighbourhood"])
def test_blend_displacement_still_meets_waypoints(adjust: str) -> None:
    path, points = loop_case()
    task = points.copy()
    task[0] += [-10.0, 4.0]
    plain = imitate(path, points, task, displacement="blend")
    target = plain.mapped[60] + [0.0, 15.0]  # off the loop, where the gate weight is ~0
    assert np.linalg.norm(plain.path - target, axis=1).min() > 10.0
    plan = imitate(
        path,
        points,
        task,
        waypoints=target[None],
        waypoint_tolerance=2.0,
        displacement="blend",
        adjust=adjust,
    )
    assert plan.converged and plan.ipa_iterations >= 1
    assert np.linalg.norm(plan.path - target, axis=1).min() <= 2.0


def arch_case() -> tuple[np.ndarray, np.ndarray]:
    """An arch from (-10, 0) to the goal (0, 0) rising 4 high, and its control points: the
    start, the goal and a rigid object of two more points at the goal."""
    t = np.linspace(0.0, np.pi, 200)
    path = np.c_[-5.0 - 5.0 * np.cos(t), 4.0 * np.sin(t)]
    goal = path[-1]
    return path, np.vstack([path[0], goal, goal + np.eye(2)])


def test_scaled_displacement_is_the_blend_where_the_warp_explains_the_start_goal_distance():
    # under a similarity of the whole scene ρ = 1: the warp plus the blend correction with the
    # template's straightness gate (the half-ellipse arch is 1.42 times its chord: width
    # 0.42²), and for a translation, whose displacement is the same everywhere, exactly "blend"
    path, points = arch_case()
    angle = 0.4
    rotate = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    width = straight_width(path)
    excess = np.linalg.norm(np.diff(path, axis=0), axis=1).sum() / 10.0 - 1.0
    assert width == pytest.approx(excess**2) and 0.1 < width < 0.3
    options = dict(radius=0.05, grid=0.025)
    for task in (points + SHIFT_2D, 1.7 * points @ rotate.T + SHIFT_2D):  # similarities
        scaled = imitate(path, points, task, displacement="scaled", **options)
        mapped = fit_warp(points, task).apply(path)
        oracle = mapped + blend_correction(path, mapped, width)
        np.testing.assert_allclose(scaled.mapped, oracle, atol=1e-9)
    blend = imitate(path, points, points + SHIFT_2D, displacement="blend", **options)
    scaled = imitate(path, points, points + SHIFT_2D, displacement="scaled", **options)
    np.testing.assert_allclose(scaled.mapped, blend.mapped, atol=1e-9)


def test_straight_width_narrows_the_gate_only_for_templates_shorter_than_twice_their_chord():
    line = np.c_[np.linspace(0.0, 10.0, 50), np.zeros(50)]
    assert straight_width(line) == 1e-3  # on the chord: the floor
    t = np.linspace(0.0, np.pi, 400)
    for height in (1.0, 3.0, 5.0, 10.0):  # arches 10 wide
        arch = np.c_[-5.0 * np.cos(t), height * np.sin(t)]
        excess = np.linalg.norm(np.diff(arch, axis=0), axis=1).sum() / 10.0 - 1.0
        assert straight_width(arch) == pytest.approx(min(1.0, max(excess**2, 1e-3)))
    assert straight_width(np.c_[-5.0 * np.cos(t), 10.0 * np.sin(t)]) == 1.0  # L > 2 D
    assert straight_width(np.zeros((5, 2))) == 1.0  # no chord


@pytest.mark.parametrize("factor", [2.0, 4.0])
def test_scaled_displacement_grows_the_shape_with_the_start_goal_distance(factor: float):
    # the start moves away from the goal along the chord, the object at the goal stays: the
    # warp stretches the arch along the chord only, "scaled" also raises it by about
    # sqrt(factor) (ρ = factor, σ = ρ^0.5), still from the task's start to its goal
    path, points = arch_case()
    task = points.copy()
    task[0] = factor * points[0]
    options = dict(radius=0.05, grid=0.025)
    blend = imitate(path, points, task, displacement="blend", **options)
    scaled = imitate(path, points, task, displacement="scaled", **options)
    rise = scaled.mapped[:, 1].max() / blend.mapped[:, 1].max()
    assert 0.7 * np.sqrt(factor) <= rise <= np.sqrt(factor) + 1e-9
    np.testing.assert_allclose(scaled.mapped[0], task[0], atol=1e-9)
    np.testing.assert_allclose(scaled.path[0], task[0], atol=1e-9)
    assert np.linalg.norm(scaled.path[-1] - task[1]) <= 2 * options["grid"]
    assert np.linalg.norm(scaled.mapped[-1] - task[1]) <= 1e-9


def turned(angle: float) -> np.ndarray:
    return np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])


def test_rigid_beyond_start_tells_a_start_and_one_rigid_object_from_a_scene() -> None:
    path, points = arch_case()  # the start, the goal and two more points of an object there
    task = points @ turned(0.3).T + SHIFT_2D
    task[0] = [-25.0, 3.0]  # the start moves on its own
    assert rigid_beyond_start(path, points, task)
    assert rigid_beyond_start(path[:, None], points, task)  # (p, m, d) alike
    assert rigid_beyond_start(path, points[:2], task[:2])  # a start and a goal only
    whole = points @ turned(0.3).T + SHIFT_2D  # the start moved with the object: ρ = 1
    assert not rigid_beyond_start(path, points, whole)
    assert not rigid_beyond_start(path, points, points)
    grown = task.copy()
    grown[1:] = 1.001 * task[1:]  # the object grew: not rigid
    assert not rigid_beyond_start(path, points, grown)
    mirrored = task.copy()
    mirrored[1:, 0] *= -1.0  # a reflection is no rigid motion
    assert not rigid_beyond_start(path, points, mirrored)
    assert not rigid_beyond_start(path[1:], points, task)  # no control point at the start
    assert not rigid_beyond_start(path, points[:1], task[:1])  # nothing beyond the start
    nan = task.copy()
    nan[2, 0] = np.nan
    assert not rigid_beyond_start(path, points, nan)
    # the batch test is the single one, item by item, past each item's count
    starts = np.stack([path[:1]] * 4)
    sources = np.stack([points] * 4)
    targets = np.stack([task, grown, mirrored, nan])
    counts = np.array([4, 4, 4, 2])
    np.testing.assert_array_equal(
        rigid_beyond_start_batch(starts, sources, targets, counts), [True, False, False, True]
    )


@pytest.mark.parametrize("d", [2, 3])
def test_rigid_beyond_start_single_and_batch_agree_around_the_tolerance(d: int) -> None:
    rng = np.random.default_rng(90 + d)
    starts, sources, targets, counts, single = [], [], [], [], []
    for n in range(60):
        k = int(rng.integers(2, 7))
        path = rng.uniform(-50, 50, (10, d))
        src = np.vstack([path[0], rng.uniform(-50, 50, (k - 1, d))])
        q, _ = np.linalg.qr(rng.normal(size=(d, d)))
        q *= np.sign(np.linalg.det(q))  # a rotation
        dst = src @ q.T + rng.uniform(-20, 20, d)
        if n % 5:  # else the start moves with the rest: the whole scene moved rigidly
            dst[0] = rng.uniform(-50, 50, d)
        scale = np.abs(dst[1:] - dst[1:].mean(0)).max() if k > 2 else 1.0
        dst[1:] += rng.normal(size=(k - 1, d)) * scale * [0.0, 1e-8, 1e-5][n % 3]
        if n % 7 == 0:
            dst[1:, 0] *= -1  # a reflection
        single.append(rigid_beyond_start(path, src, dst))
        starts.append(path[:1])
        sources.append(np.vstack([src, np.full((7 - k, d), np.nan)]))
        targets.append(np.vstack([dst, np.full((7 - k, d), np.nan)]))
        counts.append(k)
    batch = rigid_beyond_start_batch(np.stack(starts), np.stack(sources), np.stack(targets),
                                     np.array(counts))  # fmt: skip
    np.testing.assert_array_equal(batch, single)
    assert 10 < sum(single) < 50  # both outcomes are tested


def test_auto_displacement_scales_for_a_rigid_object_and_blends_for_a_scene() -> None:
    path, points = arch_case()
    options = dict(radius=0.05, grid=0.025)
    rigid = points.copy()
    rigid[0] = 3.0 * points[0]  # the start moves away, the object at the goal stays
    scene = np.vstack([rigid, [[-20.0, 9.0], [-5.0, -8.0]]])  # and two scene points ...
    source = np.vstack([points, [[-19.0, 8.0], [-6.0, -7.0]]])  # ... that moved apart
    auto = imitate(path, points, rigid, **options)  # the default
    np.testing.assert_allclose(
        auto.mapped, imitate(path, points, rigid, displacement="scaled", **options).mapped
    )
    assert (
        auto.mapped[:, 1].max()
        > 1.3 * imitate(path, points, rigid, displacement="blend", **options).mapped[:, 1].max()
    )  # the shape grows with the reach
    blend = imitate(path, source, scene, displacement="blend", **options)
    np.testing.assert_array_equal(imitate(path, source, scene, **options).mapped, blend.mapped)


def test_auto_anchors_a_rigid_object_task_at_its_waypoint() -> None:
    # a start moved on its own, a rigid object at the goal and a waypoint above the arch: the
    # template is cut at its step nearest the waypoint and each piece moved from its ends (the
    # task's start or the waypoint, the waypoint or the goal) as a DMP moves a start and goal
    path, points = arch_case()
    task = points.copy()
    task[0] = points[0] + [-1.0, 0.5]
    waypoint = np.array([-5.0, 5.5])
    options = dict(radius=0.05, grid=0.025, waypoints=waypoint[None], waypoint_tolerance=0.1)
    plan = imitate(path, points, task, **options)
    assert plan.converged and plan.waypoints_met.all()
    step = int(np.argmin(np.linalg.norm(plan.mapped - waypoint, axis=1)))
    assert abs(step - 100) <= 10  # the arch's top, where the waypoint is
    if plan.ipa_iterations == 0:  # the warped path passes through the waypoint itself
        np.testing.assert_allclose(plan.mapped[step], waypoint, atol=1e-9)
    np.testing.assert_allclose(plan.mapped[0], task[0], atol=1e-9)
    np.testing.assert_allclose(plan.mapped[-1], task[1], atol=1e-9)
    # each piece is the template's translated and scaled: the far half keeps its shape
    far = plan.mapped[step:] - plan.mapped[-1]
    ref = path[step:] - path[-1]
    scale = np.linalg.norm(waypoint - task[1]) / np.linalg.norm(path[step] - path[-1])
    np.testing.assert_allclose(far[-20:], np.sqrt(scale) * ref[-20:], atol=0.05)
    scaled = imitate(path, points, task, displacement="scaled", **options)
    assert not np.allclose(scaled.mapped, plan.mapped)


def test_auto_anchors_at_every_waypoint_in_path_order_and_leaves_an_end_one_to_ipa() -> None:
    path, points = arch_case()
    task = points.copy()
    task[0] = points[0] + [-1.0, 0.5]
    # a later one, an earlier one and one by the start (left to IPA)
    waypoints = np.array([[-1.5, 3.5], [-8.5, 3.0], task[0] + [0.05, 0.05]])
    correction = anchored_correction(
        path[:, None], points, task, list(waypoints), -1, 0.0, "thin_plate_spline"
    )
    mapped = fit_warp(points, task).apply(path) + correction[:, 0]
    near = [int(np.argmin(np.linalg.norm(mapped - w, axis=1))) for w in waypoints[:2]]
    assert near[1] < 100 < near[0]  # each waypoint at its own step, in path order
    for step, w in zip(near, waypoints[:2], strict=True):
        np.testing.assert_allclose(mapped[step], w, atol=1e-9)
    np.testing.assert_allclose(mapped[[0, -1]], task[:2], atol=1e-9)
    assert np.isfinite(mapped).all() and np.abs(np.diff(mapped, axis=0)).max() < 0.5
    options = dict(radius=0.05, grid=0.025, waypoints=waypoints, waypoint_tolerance=0.1)
    plan = imitate(path, points, task, **options)
    assert plan.converged and plan.waypoints_met.all()


def test_auto_anchors_only_the_constrained_marker() -> None:
    path, points = arch_case()
    lift = np.array([0.0, 1.0])
    three = np.stack([path + lift, path + 0.5 * lift, path], axis=1)  # (p, 3, 2), hand last
    task = points.copy()
    task[0] = points[0] + [-1.0, 0.5]
    waypoint = np.array([-5.0, 5.5])
    options = dict(radius=0.05, grid=0.025, waypoints=waypoint[None], waypoint_tolerance=0.1)
    plan = imitate(three, points, task, **options)
    assert plan.converged and plan.waypoints_met.all() and plan.ipa_iterations == 0
    # the other markers as "scaled" moves them (without IPA: the hand needed no step)
    scaled = imitate(three, points, task, displacement="scaled", radius=0.05, grid=0.025)
    np.testing.assert_allclose(plan.mapped[:, :2], scaled.mapped[:, :2], atol=1e-9)
    assert not np.allclose(plan.mapped[:, 2], scaled.mapped[:, 2])
    single = imitate(path, points, task, **options)  # the hand alone plans the same
    np.testing.assert_allclose(plan.mapped[:, 2], single.mapped, atol=1e-9)


def test_neighbourhood_pairs_carry_the_stretch_around_the_waypoint_step_onto_it() -> None:
    # one waypoint 15 px off a straight reach of 101 steps: "pair" pins the nearest step l to
    # it, "neighbourhood" also pins l ± 3 (3% of the steps) moved by the same offset, so the
    # warped path there is the old one translated
    path = np.c_[np.linspace(0.0, 200.0, 101), np.zeros(101)]
    points = np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 80.0], [0.0, 80.0]])
    target = np.array([100.0, 15.0])
    options = dict(waypoints=target[None], waypoint_tolerance=2.0, displacement="warp")
    pair = imitate(path, points, points, adjust="pair", **options)
    near = imitate(path, points, points, adjust="neighbourhood", **options)
    assert pair.converged and near.converged
    assert len(pair.control_source) == len(points) + 1
    assert len(near.control_source) == len(points) + 3
    step = int(np.flatnonzero((path == near.control_source[len(points)]).all(1))[0])
    assert abs(step - 50) <= 1  # the route step nearest the waypoint
    steps = [step, step - 3, step + 3]
    np.testing.assert_allclose(near.control_source[len(points) :], path[steps])
    offset = near.control_target[len(points)] - path[step]
    np.testing.assert_allclose(near.mapped[steps], path[steps] + offset, atol=1e-9)
    assert np.linalg.norm(near.path - target, axis=1).min() <= 2.0
    # the pair lifts one point, the path falls away on both sides; the neighbourhood lifts the
    # stretch l - 3 … l + 3 as a whole (within 0.05 px of the waypoint's height)
    around = slice(step - 3, step + 4)
    assert np.abs(near.mapped[around, 1] - 15.0).max() <= 0.05
    assert np.abs(pair.mapped[around, 1] - 15.0).max() >= 0.1
