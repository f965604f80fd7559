import warnings

import numpy as np

from tpi_logs.vision.stereo import project, stereo_match, triangulate, triangulate_path


def _points(rng, n):
    return np.column_stack(
        [rng.uniform(-0.3, 0.3, n), rng.uniform(-0.2, 0.2, n), rng.uniform(0.25, 1.5, n)]
    )


def test_triangulate_inverts_projection(rig):
    X = _points(np.random.default_rng(1), 500).reshape(50, 10, 3)
    points, error = triangulate(project(X, rig.left), project(X, rig.right), rig)
    assert points.shape == X.shape and error.shape == X.shape[:-1]
    assert np.abs(points - X).max() < 1e-9
    assert error.max() < 1e-8


def test_reprojection_error_reflects_vertical_mismatch(rig):
    X = _points(np.random.default_rng(2), 20)
    left, right = project(X, rig.left), project(X, rig.right)
    right[:, 1] += 1.0  # one pixel off the epipolar line
    _, error = triangulate(left, right, rig)
    assert np.allclose(error, 0.5, atol=1e-3)  # split between the two views


def test_nan_and_behind_give_nan(rig):
    X = _points(np.random.default_rng(3), 3)
    left, right = project(X, rig.left), project(X, rig.right)
    left[0] = np.nan
    right[1, 0] = left[1, 0] + 5.0  # negative disparity: behind the rig
    points, error = triangulate(left, right, rig)
    assert np.isnan(points[:2]).all() and np.isnan(error[:2]).all()
    assert np.allclose(points[2], X[2])


def test_stereo_match_recovers_pairs_on_the_epipolar_line(rig):
    rng = np.random.default_rng(4)
    X = _points(rng, 60)
    desc = rng.normal(size=(60, 128)).astype(np.float32)
    order = rng.permutation(60)
    left = project(X, rig.left)
    right = project(X, rig.right)[order]
    right_desc = desc[order] + rng.normal(0, 0.05, (60, 128)).astype(np.float32)
    # a decoy: the same descriptor as left feature 0, but 6 px off its epipolar line
    decoy = project(X[:1], rig.right) + np.array([0.0, 6.0])
    i, j = stereo_match(
        left, desc, np.vstack([right, decoy]), np.vstack([right_desc, desc[:1]]), rig
    )
    assert len(i) >= 55
    assert np.array_equal(order[j], i)


def test_parallel_rays_give_nan_without_a_warning(rig):
    """Zero disparity (the same pixel in both views) has no finite point: NaN, not inf or 1e16."""
    same = np.array([[160.0, 120.0], [0.0, 0.0], [100.0, 50.0], [3.0, 7.0], [319.0, 239.0]])
    X = np.array([[0.1, -0.05, 0.8]])  # and one ordinary point beside them
    left, right = np.vstack([same, project(X, rig.left)]), np.vstack([same, project(X, rig.right)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any RuntimeWarning (divide by zero, invalid) fails
        points, error = triangulate(left, right, rig)
    assert np.isnan(points[:-1]).all() and np.isnan(error[:-1]).all()
    np.testing.assert_allclose(points[-1], X[0], atol=1e-9)


def _reach(steps: int = 60) -> np.ndarray:
    """A smooth hand reach (steps, 1, 3) in metres: 0.3 m sideways, 0.15 m deeper, a lift."""
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, steps))  # minimum-jerk-like timing
    xyz = np.column_stack([-0.15 + 0.3 * s, 0.05 - 0.08 * np.sin(np.pi * s), 0.35 + 0.15 * s])
    return xyz[:, None, :]


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=-1).sum())


def test_triangulate_path_removes_lattice_depth_jitter(rig):
    """Plans snapped to the 1 px lattice: the 3-D path length error (APD) drops by a large
    factor, the points move from the raw triangulation only within the quantisation bound."""
    from tpi_logs.metrics import path_metrics

    truth = _reach()
    left, right = (np.round(project(truth, cal)) for cal in (rig.left, rig.right))
    raw, _ = triangulate(left, right, rig)
    path, error = triangulate_path(left, right, rig, grid=1.0)
    assert path.shape == truth.shape and error.shape == truth.shape[:-1]
    apd_raw = abs(_length(raw) - _length(truth))
    apd = abs(_length(path) - _length(truth))
    assert apd_raw > 0.02  # the zig-zag in depth: > 20 mm on a ~0.36 m path
    assert apd < apd_raw / 5
    # each camera's coordinates move by at most one step: 2 px of disparity at most
    fb = rig.left.P[0, 0] * rig.baseline
    z = raw[..., 2]
    bound = z * z * 2.0 / (fb - 2.0 * z)
    assert (np.abs(path[..., 2] - z) <= bound).all()
    assert error.max() <= np.sqrt(2.0) + 1e-9
    mm = {k: 1000.0 * v[:, 0] for k, v in (("raw", raw), ("path", path), ("truth", truth))}
    r2_raw = path_metrics(mm["raw"], mm["truth"]).r2
    assert path_metrics(mm["path"], mm["truth"]).r2 >= r2_raw
    assert path_metrics(mm["path"], mm["truth"]).msd < path_metrics(mm["raw"], mm["truth"]).msd


def test_triangulate_path_columns_are_separate_paths(rig):
    """Plans padded with NaN to one length as columns give each plan's own reconstruction."""
    long_, short = _reach(60), _reach(41) + np.array([0.02, 0.0, 0.05])
    views = {
        c: [np.round(project(p, cal)) for p in (long_, short)]
        for c, cal in (("left", rig.left), ("right", rig.right))
    }
    alone = [triangulate_path(views["left"][k], views["right"][k], rig)[0] for k in (0, 1)]
    padded = {c: np.full((60, 2, 2), np.nan) for c in views}
    for c, (a, b) in views.items():
        padded[c][:, 0], padded[c][:41, 1] = a[:, 0], b[:, 0]
    both, _ = triangulate_path(padded["left"], padded["right"], rig)
    np.testing.assert_allclose(both[:, 0], alone[0][:, 0], atol=1e-12)
    np.testing.assert_allclose(both[:41, 1], alone[1][:, 0], atol=1e-12)
    assert np.isnan(both[41:, 1]).all()


def _disagreeing_plans(rig, steps: int = 60) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lattice plans (steps, 1, 2) of a reach at 0.35-0.5 m whose right plan went astray, as
    in a pair of the sample study: 7 px below the left's rows and, mid-path, shifted right
    until the disparity (~26 px at the ends) is 0.3 px. The mask marks the points whose
    disparity is below half a px."""
    truth = _reach(steps)
    left, right = project(truth, rig.left), project(truth, rig.right)
    disparity = left[..., 0] - right[..., 0]
    bump = np.sin(np.linspace(0.0, np.pi, steps))[:, None] ** 4  # 0 at the ends, 1 mid-path
    right[..., 0] += bump * (disparity - 0.3)
    right[..., 1] += 7.0
    near_zero = (left[..., 0] - right[..., 0]) < 0.5
    return np.round(left), np.round(right), near_zero


def test_triangulate_path_drops_points_without_resolvable_disparity(rig):
    """Where the two plans' disparity collapses below one grid step the point would land
    metres away (tens of metres for a reach at half a metre): those points are NaN, the
    others are the points ``triangulate`` gives the smoothed plans."""
    from tpi_logs.vision.smoothing import smooth_path
    from tpi_logs.vision.stereo import depth_limit

    left, right, near_zero = _disagreeing_plans(rig)
    assert near_zero.sum() >= 2
    unbounded, _ = triangulate(smooth_path(left, smoothing_px=1.0),
                               smooth_path(right, smoothing_px=1.0), rig)  # fmt: skip
    assert np.nanmax(unbounded[..., 2]) > 10.0  # what the plan's 3-D path was without a bound
    path, error = triangulate_path(left, right, rig, grid=1.0)
    limit = depth_limit(rig, 1.0)
    assert limit == rig.left.P[0, 0] * rig.baseline  # f b / 1 px: 12.9 m for this rig
    dropped = np.isnan(path[..., 2])
    assert dropped[near_zero].all() and np.isnan(error[dropped]).all()
    np.testing.assert_array_equal(dropped, ~(unbounded[..., 2] < limit))
    np.testing.assert_array_equal(path[~dropped], unbounded[~dropped])
    assert np.nanmax(path[..., 2]) < limit


def test_triangulate_keeps_far_points_unless_bounded(rig):
    """Exact projections of a point 30 m away (0.43 px disparity) triangulate by default and
    are dropped with ``min_disparity=1`` px; 5 m (2.6 px) stays either way."""
    X = np.array([[0.1, 0.0, 30.0], [0.1, 0.0, 5.0]])
    left, right = project(X, rig.left), project(X, rig.right)
    points, _ = triangulate(left, right, rig)
    np.testing.assert_allclose(points, X, rtol=1e-6)
    bounded, error = triangulate(left, right, rig, min_disparity=1.0)
    assert np.isnan(bounded[0]).all() and np.isnan(error[0])
    np.testing.assert_allclose(bounded[1], X[1], rtol=1e-6)
