"""``imitate`` end to end: self-mapping, affine tasks, markers, batch = loop, IPA, obstacles."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tpi_logs import Obstacle, Plan, Waypoint, imitate
from tpi_logs.errors import TpiError
from tpi_logs.imitation import imitate_batch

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
    assert np.linalg.norm(plan.path - path, axis=1).max() <= radius + 1e-9
    np.testing.assert_array_equal(plan.path[0], plan.mapped[0])
    assert plan.bending_energy < 1e-9 and plan.converged and plan.ipa_iterations == 0


@SETTINGS
@given(seed=st.integers(0, 10**6))
def test_affine_task_gives_the_affine_image_of_the_template_path(seed: int) -> None:
    path, points = template_case(seed)
    A, t = affine(seed + 1)
    plan = imitate(path, points, points @ A.T + t)
    expected = path @ A.T + t
    np.testing.assert_allclose(plan.mapped, expected, atol=1e-7)
    assert np.linalg.norm(plan.path - expected, axis=1).max() <= 2.0 + 1e-7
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
@given(seed=st.integers(0, 10**6), shift=st.floats(10.0, 40.0), where=st.floats(0.2, 0.8))
def test_ipa_meets_a_reachable_waypoint_within_tolerance(
    seed: int, shift: float, where: float
) -> None:
    path, points = template_case(seed)
    A, t = affine(seed)
    step = int(where * (len(path) - 1))
    normal = np.array([-1.0, 1.0]) / np.sqrt(2.0)
    waypoint = Waypoint(path[step] @ A.T + t + shift * normal, tolerance=2.5)
    plan = imitate(path, points, points @ A.T + t, waypoints=[waypoint])
    assert plan.converged and plan.waypoints_met.tolist() == [True]
    assert np.linalg.norm(plan.path - waypoint.position, axis=1).min() <= 2.5
    plain = imitate(path, points, points @ A.T + t)
    missed = np.linalg.norm(plain.path - waypoint.position, axis=1).min() > 2.5
    assert (plan.ipa_iterations >= 1) == missed and plan.ipa_iterations <= 10
    assert len(plan.control_source) == len(points) + plan.ipa_iterations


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
    assert np.linalg.norm(plan.path - expected, axis=1).max() <= 0.002 + 1e-12
    np.testing.assert_allclose(plan.path[1:] / 0.001, np.round(plan.path[1:] / 0.001), atol=1e-9)


def test_degenerate_control_points_fall_back_with_a_warning() -> None:
    path, _ = template_case(9)
    plan = imitate(path, path[:1], path[:1] + SHIFT_2D)
    assert plan.warp.kind == "translation"
    assert any("translation" in w for w in plan.warnings)
    assert np.linalg.norm(plan.path - (path + SHIFT_2D), axis=1).max() <= 2.0
    assert isinstance(plan, Plan)


def test_bad_inputs_are_clear_errors() -> None:
    path, points = template_case(10)
    broken = path.copy()
    broken[5, 1] = np.nan
    with pytest.raises(TpiError, match="template path 0: contains NaN"):
        imitate(broken, points, points)
    with pytest.raises(TpiError, match="control points 0"):
        imitate(path, points, points[:-1])
    with pytest.raises(TpiError, match="unknown route"):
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
