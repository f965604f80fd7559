"""The study's compiled triangulation against ``vision.stereo``'s LAPACK one (the oracle)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.factories import distorted_pair, rectified_pair
from tpi_logs import compiled
from tpi_logs.evaluation import kernels
from tpi_logs.evaluation.geometry import triangulate_many
from tpi_logs.template import Calibration, StereoCalibration
from tpi_logs.vision.stereo import project, triangulate, triangulate_path


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    compiled.ready(wait=True)


def verged_pair() -> StereoCalibration:
    """Two cameras 10 cm apart, the right one turned 8° towards the left: not rectified."""
    K = np.array([[300.0, 0, 160], [0, 290.0, 120], [0, 0, 1]])
    a = np.radians(-8.0)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    t = -R @ np.array([0.1, 0.01, 0.0])
    left = Calibration(320, 240, K, np.zeros(5), np.eye(3), np.hstack([K, np.zeros((3, 1))]))
    right = Calibration(320, 240, K, np.zeros(5), np.eye(3), K @ np.hstack([R, t[:, None]]))
    return StereoCalibration(left, right)


def observed(stereo: StereoCalibration, n: int, noise: float, seed: int) -> tuple[np.ndarray, ...]:
    """Pixels of n points 0.2-3 m in front of the cameras, each camera with its own noise."""
    rng = np.random.default_rng(seed)
    xyz = np.column_stack([rng.uniform(-0.4, 0.4, (n, 2)), rng.uniform(0.2, 3.0, n)])
    left = project(xyz, stereo.left) + rng.normal(0, noise, (n, 2))
    right = project(xyz, stereo.right) + rng.normal(0, noise, (n, 2))
    return left, right, xyz


def projections(stereo: StereoCalibration) -> np.ndarray:
    return np.stack([stereo.left.P, stereo.right.P])


@pytest.mark.parametrize("pair", [rectified_pair, distorted_pair, verged_pair])
@pytest.mark.parametrize("noise", [0.0, 0.7, 5.0])
def test_points_are_the_svd_solution(pair, noise: float) -> None:
    stereo = pair()
    left, right, xyz = observed(stereo, 2000, noise, seed=int(noise * 10))
    expected, _ = triangulate(left, right, stereo)
    got = kernels.triangulate_points(left, right, projections(stereo))
    assert np.array_equal(np.isnan(got), np.isnan(expected))
    assert np.isfinite(got).mean() > 0.9
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
    if noise == 0.0:  # and both are the points that were seen
        np.testing.assert_allclose(got, xyz, rtol=1e-9)


def test_refused_pairs_are_nan_as_in_triangulate() -> None:
    """Not finite, behind the cameras, or at infinity (zero disparity): NaN, as the oracle."""
    stereo = rectified_pair()
    left, right, _ = observed(stereo, 6, 0.3, seed=1)
    left[0, 1] = np.nan
    right[1, 0] = np.inf
    behind = np.array([[0.1, 0.05, -1.0]])
    left[2], right[2] = project(behind, stereo.left)[0], project(behind, stereo.right)[0]
    right[3] = left[3]  # parallel rays
    expected, _ = triangulate(left, right, stereo)
    got = kernels.triangulate_points(left, right, projections(stereo))
    assert np.isnan(got[:4]).all() and np.isnan(expected[:4]).all()
    np.testing.assert_allclose(got[4:], expected[4:], rtol=1e-9)


def test_shapes_are_kept() -> None:
    stereo = distorted_pair()
    left, right, _ = observed(stereo, 24, 0.5, seed=2)
    got = kernels.triangulate_points(left.reshape(4, 6, 2), right.reshape(4, 6, 2),
                                     projections(stereo))  # fmt: skip
    assert got.shape == (4, 6, 3)
    np.testing.assert_array_equal(
        got.reshape(-1, 3), kernels.triangulate_points(left, right, projections(stereo))
    )
    with pytest.raises(ValueError, match="must both be"):
        kernels.triangulate_points(left, right[:3], projections(stereo))


def test_python_twin_gives_the_same_bits() -> None:
    stereo = verged_pair()
    left, right, _ = observed(stereo, 40, 1.0, seed=3)
    P = projections(stereo)
    np.testing.assert_array_equal(
        kernels.python_twin().dlt_points(left, right, P), kernels.dlt_points(left, right, P)
    )


def test_study_paths_are_triangulate_path() -> None:
    """``triangulate_many`` on lattice plans of several lengths: ``triangulate_path`` of each."""
    stereo = rectified_pair()
    rng = np.random.default_rng(4)
    runs = []
    for steps in (30, 41, 41, 55):
        x, y = np.linspace(-0.1, 0.15, steps), np.linspace(0.05, -0.05, steps)
        xyz = np.column_stack([x, y, 0.5 + 0.1 * np.sin(np.linspace(0, 3, steps))])
        left = np.round(project(xyz, stereo.left) + rng.normal(0, 0.2, (steps, 2)))
        right = np.round(project(xyz, stereo.right) + rng.normal(0, 0.2, (steps, 2)))
        runs.append((left, right))

    class Scene:  # triangulate_many reads only the calibration
        calibration = stereo

    got = triangulate_many([(a, b, Scene) for a, b in runs], grid=1.0)  # type: ignore[misc]
    for (left, right), points in zip(runs, got, strict=True):
        expected, _ = triangulate_path(left[:, None], right[:, None], stereo, grid=1.0)
        assert points.shape == (len(left), 3)
        np.testing.assert_allclose(points, expected[:, 0], rtol=1e-9, atol=1e-12)
