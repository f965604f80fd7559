"""Template fusion: common time base, weighted mean, fused plans closer to the truth."""

from __future__ import annotations

import numpy as np
import pytest

from tpi_logs.errors import TpiError
from tpi_logs.imitation.adjust import Waypoint
from tpi_logs.imitation.fuse import (
    aligned_paths,
    condition,
    fuse_paths,
    imitate_fused,
    normalised_weights,
    progress,
)
from tpi_logs.imitation.plan import imitate
from tpi_logs.resample import resample


def _truth(steps: int) -> np.ndarray:
    """A curved reach in pixels, sampled at ``steps`` equal times."""
    t = np.linspace(0, 1, steps)[:, None]
    return np.hstack([60 + 180 * t, 200 - 120 * t - 60 * np.sin(np.pi * t)])


def _msd(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.sum((a - b) ** 2, axis=-1)))


def test_resample_keeps_ends_and_reproduces_a_smooth_path():
    fine = _truth(200)
    coarse = resample(_truth(30), 200)
    np.testing.assert_allclose(coarse[[0, -1]], fine[[0, -1]])
    assert np.abs(coarse - fine).max() < 0.05
    np.testing.assert_array_equal(resample(fine, 200), fine)
    assert resample(fine[:1], 5).shape == (5, 2)


@pytest.mark.parametrize("align", ["arc", "time", "dtw"])
def test_fusing_copies_returns_the_path(align):
    path = _truth(47)
    np.testing.assert_allclose(fuse_paths([path, path, path], [0.2, 0.5, 0.3], align=align), path)


def test_weights_pull_towards_their_template():
    shift = np.array([10.0, 0.0])
    a, b = _truth(40), _truth(40) + shift
    np.testing.assert_allclose(fuse_paths([a, b], [3, 1]), a + shift / 4)


def test_fused_noisy_demonstrations_are_closer_to_the_truth_than_each_one():
    rng = np.random.default_rng(21)
    truth = _truth(60)
    demos = []
    for _ in range(6):
        steps = int(rng.integers(45, 80))
        t = np.linspace(0, 1, steps)[:, None]
        wobble = rng.normal(0, 6, (1, 2)) * np.sin(np.pi * t) + rng.normal(0, 2, (1, 2)) * np.sin(
            2 * np.pi * t
        )
        demos.append(resample(truth, steps) + wobble)
    fused = fuse_paths(demos)
    single = [_msd(resample(d, len(truth)), truth) for d in demos]
    fused_msd = _msd(resample(fused, len(truth)), truth)
    assert fused_msd < 0.5 * np.mean(single)
    assert abs(len(fused) - np.mean([len(d) for d in demos])) <= 0.5


@pytest.mark.parametrize(
    ("weights", "message"),
    [([1, 2], "2 weights given for 3 templates"), ([1, -1, 1], ">= 0"), ([0, 0, 0], "not all 0")],
)
def test_bad_weights_are_clear_errors(weights, message):
    with pytest.raises(TpiError, match=message):
        normalised_weights(weights, 3)
    with pytest.raises(TpiError, match="at least one template"):
        normalised_weights(None, 0)


def _scene_points(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Template control points (start first), a known task map of them, and the template path."""
    start, goal = np.array([60.0, 200.0]), np.array([240.0, 80.0])
    targets = goal + rng.uniform(-25, 25, (6, 2))
    source = np.vstack([start, [20.0, 40.0], targets])
    task_map = similarity_map(8.0, 1.05, (10.0, -6.0))
    return source, source @ task_map[:, :2].T + task_map[:, 2], task_map


def similarity_map(angle: float, scale: float, shift: tuple[float, float]) -> np.ndarray:
    a = np.deg2rad(angle)
    R = scale * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return np.hstack([R, np.asarray(shift)[:, None]])


def test_fusing_copies_of_one_template_gives_its_single_plan():
    rng = np.random.default_rng(22)
    source, target, _ = _scene_points(rng)
    path = _truth(50)
    single = imitate(path, source, target)
    fused = imitate_fused([(path, source)] * 3, target)
    np.testing.assert_allclose(fused.path, single.path, atol=1e-6)
    assert fused.warnings[0].startswith("fused 3 templates, weights 0.333 0.333 0.333")


@pytest.mark.parametrize("displacement", ["warp", "blend", "scaled", "auto"])
def test_fusing_copies_moves_each_template_like_a_single_plan(displacement):
    rng = np.random.default_rng(23)
    source, target, _ = _scene_points(rng)
    path = _truth(50)
    single = imitate(path, source, target, displacement=displacement)
    fused = imitate_fused([(path, source)] * 3, target, displacement=displacement)
    np.testing.assert_allclose(fused.mapped, single.mapped, atol=1e-6)
    other = "blend" if displacement == "warp" else "warp"
    assert not np.allclose(imitate(path, source, target, displacement=other).mapped, single.mapped)


def test_fused_plan_is_closer_to_the_truth_and_still_meets_the_waypoint():
    rng = np.random.default_rng(23)
    source, target, task_map = _scene_points(rng)
    truth = _truth(60) @ task_map[:, :2].T + task_map[:, 2]  # the demonstrated reach, in the task
    demos = []
    for _ in range(5):
        steps = int(rng.integers(45, 75))
        t = np.linspace(0, 1, steps)[:, None]
        demos.append(resample(_truth(60), steps) + rng.normal(0, 7, (1, 2)) * np.sin(np.pi * t))
    singles = [imitate(d, source, target) for d in demos]
    fused = imitate_fused([(d, source) for d in demos], target)
    single_msd = np.mean([_msd(resample(p.path, 60), truth) for p in singles])
    fused_msd = _msd(resample(fused.path, 60), truth)
    assert fused_msd < 0.6 * single_msd
    waypoint = Waypoint(truth[30] + np.array([0.0, 12.0]), tolerance=2.0)
    assert np.linalg.norm(fused.path - waypoint.position, axis=1).min() > 5.0
    met = imitate_fused([(d, source) for d in demos], target, waypoints=[waypoint])
    assert met.converged and met.waypoints_met.all()
    assert np.linalg.norm(met.path - waypoint.position, axis=1).min() <= 2.0


def test_arclength_alignment_keeps_the_shape_of_paths_timed_differently():
    truth = _truth(400)
    t = np.linspace(0, 1, 90)
    early = resample(truth, 400)[np.rint((t**0.6) * 399).astype(int)]  # fast, then slow
    late = resample(truth, 400)[np.rint((t**1.6) * 399).astype(int)]  # slow, then fast
    by_time = fuse_paths([early, late], align="time")
    by_arc = fuse_paths([early, late], align="arc")

    def off_shape(path):  # distance of each point to the true curve
        return np.linalg.norm(path[:, None] - truth[None], axis=2).min(1).max()

    assert off_shape(by_arc) < 1.0 < 0.2 * off_shape(by_time)
    # the fused timing is the mean one: its half-length point comes between the two paths'
    halfway = [np.searchsorted(progress(p), 0.5) / (len(p) - 1) for p in (early, by_arc, late)]
    assert halfway[0] < halfway[1] < halfway[2]
    by_dtw = fuse_paths([early, late], align="dtw")
    assert off_shape(by_dtw) < 0.5 * off_shape(by_time)
    with pytest.raises(TpiError, match="align must be one of"):
        fuse_paths([early, late], align="warp")


def test_dtw_alignment_matches_the_shifted_feature_of_each_template():
    # two templates with the same bump at different times: time alignment averages two half
    # bumps, the time warping matches the bumps and keeps one bump of full height
    t = np.linspace(0, 1, 300)
    bump = lambda c: np.stack([t, 10 * np.exp(-(((t - c) / 0.05) ** 2))], axis=1)  # noqa: E731
    a, b = bump(0.47), bump(0.53)  # 18 steps apart: within the band (0.1 · 300 steps)
    by_time = fuse_paths([a, b], align="time")
    by_dtw = fuse_paths([a, b], align="dtw")
    assert by_time[:, 1].max() < 7.5 < 9.0 < by_dtw[:, 1].max() <= 10.0 + 1e-9
    np.testing.assert_array_equal(by_dtw[[0, -1]], by_time[[0, -1]])  # the ends stay


def test_the_dtw_kernel_and_its_python_twin_give_the_same_bits():
    from tpi_logs.compiled import ready
    from tpi_logs.imitation import kernels

    ready(wait=True)
    rng = np.random.default_rng(5)
    for S, T, D in ((40, 40, 2), (30, 45, 3), (25, 18, 6)):
        mean, path = rng.normal(size=(S, D)), rng.normal(size=(T, D))
        band = float(max(abs(S - T) + 2, 0.2 * S))
        fast_out, twin_out = np.empty((S, D)), np.empty((S, D))
        kernels.dtw_means(mean, path, band, fast_out)
        kernels.python_twin().dtw_means(mean, path, band, twin_out)
        np.testing.assert_array_equal(fast_out, twin_out)
        assert np.isfinite(fast_out).all()


def test_bending_weights_favour_the_templates_bent_least():
    rng = np.random.default_rng(24)
    source, target, _ = _scene_points(rng)
    path = _truth(50)
    bent = target.copy()
    bent[0] += [0.0, 40.0]  # this template's scene needs a strong bend to fit the task
    items = [(path, source, target), (path + np.array([0.0, 30.0]), source, bent)]
    fused = imitate_fused(items, bending=True)
    even = imitate_fused(items, bending=False)
    weights = [float(x) for x in fused.warnings[0].split("weights ")[1].split()]
    assert weights[0] > 0.6 > weights[1]
    assert even.warnings[0].endswith("weights 0.500 0.500")
    straight = imitate(path, source, target).path
    assert _msd(resample(fused.path, 50), straight) < _msd(resample(even.path, 50), straight)


def _bumped(amounts, steps=60):
    """Copies of one reach, each bent by ``amount`` times one bump (0 at both ends)."""
    t = np.linspace(0, 1, steps)[:, None]
    base = np.hstack([40 + 200 * t, 100 + 0 * t])
    bump = np.sin(np.pi * t) ** 2 * np.array([0.0, 1.0])
    return base, bump, [base + a * bump for a in amounts]


def test_conditioning_moves_the_fused_path_along_the_templates_spread():
    base, bump, paths = _bumped([-20.0, 0.0, 20.0, 40.0])
    w = normalised_weights(None, len(paths))
    aligned = aligned_paths(paths, w)
    mean = fuse_paths(paths)
    np.testing.assert_allclose(condition(aligned, w, []), mean)
    target = base[30] + 60.0 * bump[30]  # the templates' mean there is at 10 × bump
    out = condition(aligned, w, [Waypoint(target, tolerance=1.0)])
    shift = out - mean
    np.testing.assert_allclose(shift[[0, -1]], 0.0, atol=1e-9)  # the templates agree at the ends
    np.testing.assert_allclose(shift[:, 0], 0.0, atol=1e-9)  # they never differ in x
    # every step moves in proportion to the bump; the waypoint's step by v / (v + σ²) of the
    # miss, v the y variance and σ² = v / 2 (the mean over x and y): two thirds of it
    np.testing.assert_allclose(shift[:, 1], shift[30, 1] * bump[:, 1] / bump[30, 1], atol=1e-9)
    assert shift[30, 1] == pytest.approx(2.0 / 3.0 * 50.0, rel=0.01)  # tied to a step near 30


def test_conditioned_fusion_meets_the_waypoint_and_bends_like_the_templates():
    base, bump, paths = _bumped([-20.0, 0.0, 20.0, 40.0])
    points = np.vstack([base[0], base[-1], base[-1] + [0.0, 20.0], [140.0, 30.0]])
    target = base[30] + 60.0 * bump[30]
    options = {"waypoints": target[None], "waypoint_tolerance": 2.0, "align": "time"}
    plain = imitate_fused([(p, points) for p in paths], points, conditioned=False, **options)
    shaped = imitate_fused([(p, points) for p in paths], points, conditioned=True, **options)
    for plan in (plain, shaped):
        assert plan.converged and np.linalg.norm(plan.path - target, axis=1).min() <= 2.0
    truth = base + 60.0 * bump  # a template of the same family through the waypoint
    assert _msd(shaped.path, truth) < 0.5 * _msd(plain.path, truth)
