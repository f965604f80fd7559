import warnings

import numpy as np

from tpi_logs.vision.stereo import project, stereo_match, triangulate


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
