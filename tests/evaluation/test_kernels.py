"""The study's compiled kernels against their oracles: the triangulation against
``vision.stereo``'s LAPACK one, the metrics against ``tpi_logs.metrics`` (bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.factories import distorted_pair, rectified_pair
from tpi_logs import compiled
from tpi_logs.errors import InvalidArgumentError
from tpi_logs.evaluation import kernels
from tpi_logs.evaluation.cells import study_metrics
from tpi_logs.evaluation.geometry import triangulate_many
from tpi_logs.metrics import keyed_metrics
from tpi_logs.template import Calibration, StereoCalibration
from tpi_logs.vision.stereo import depth_limit, project, triangulate, triangulate_path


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


@pytest.mark.parametrize("min_disparity", [0.5, 1.0, 3.0])
def test_depth_bound_drops_the_points_triangulate_drops(min_disparity: float) -> None:
    """Points 0.2-60 m away, noisy: the same points beyond ``depth_limit`` are NaN in both."""
    stereo = rectified_pair()
    rng = np.random.default_rng(5)
    xyz = np.column_stack([rng.uniform(-0.4, 0.4, (3000, 2)), rng.uniform(0.2, 60.0, 3000)])
    left = project(xyz, stereo.left) + rng.normal(0, 0.5, (3000, 2))
    right = project(xyz, stereo.right) + rng.normal(0, 0.5, (3000, 2))
    expected, _ = triangulate(left, right, stereo, min_disparity=min_disparity)
    limit = depth_limit(stereo, min_disparity)
    got = kernels.triangulate_points(left, right, projections(stereo), limit)
    unbounded = kernels.triangulate_points(left, right, projections(stereo))
    dropped = np.isnan(got[:, 2]) & ~np.isnan(unbounded[:, 2])
    assert dropped.sum() > 100 and (unbounded[dropped, 2] >= limit).all()
    assert np.array_equal(np.isnan(got), np.isnan(expected))
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)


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
        kernels.python_twin().dlt_points(left, right, P, 2.0),
        kernels.dlt_points(left, right, P, 2.0),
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
    astray = runs[1][1].copy()  # the right plan of one run mid-path at zero disparity
    astray[15:25, 0] = runs[1][0][15:25, 0] - stereo.right.P[0, 2] + stereo.left.P[0, 2]
    runs.append((runs[1][0], astray))

    class Scene:  # triangulate_many reads only the calibration
        calibration = stereo

    got = triangulate_many([(a, b, Scene) for a, b in runs], grid=1.0)  # type: ignore[misc]
    for (left, right), points in zip(runs, got, strict=True):
        expected, _ = triangulate_path(left[:, None], right[:, None], stereo, grid=1.0)
        assert points.shape == (len(left), 3)
        np.testing.assert_allclose(points, expected[:, 0], rtol=1e-9, atol=1e-12)
    assert np.isnan(got[-1][18:22]).all() and np.isfinite(got[-1][:10]).all()


def lattice_path(rng: np.random.Generator, steps: int, dim: int, still: float) -> np.ndarray:
    """A lattice plan: unit steps, ``still`` of them standing (repeated points)."""
    moves = np.round(rng.normal(0, 1.5, (steps, dim))) * (rng.uniform(size=(steps, 1)) > still)
    return np.cumsum(moves, axis=0) + 100.0


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("pairs", [1, 2, 75])
def test_study_metrics_are_keyed_metrics_bit_for_bit(dim: int, pairs: int) -> None:
    """Plans of one length and humans of many (as in a study row), lattice plans that stand
    still now and then, paths longer than numpy's 128-value blocks: the same bits."""
    rng = np.random.default_rng(dim * 100 + pairs)
    length = int(rng.integers(40, 90))
    plans = [lattice_path(rng, length, dim, 0.3) for _ in range(pairs)]
    humans = [np.cumsum(rng.normal(0, 2, (int(rng.integers(30, 200)), dim)), 0)
              for _ in range(pairs)]  # fmt: skip
    humans[0] = humans[0][:length]  # one human as long as the plans: used as it is in time
    got = study_metrics("3d" if dim == 3 else "left", plans, humans)
    expected = keyed_metrics("3d" if dim == 3 else "left", plans, humans)
    assert list(got) == list(expected)  # the cells' column order
    for key in expected:
        np.testing.assert_array_equal(got[key], expected[key], err_msg=key)


def test_study_metrics_special_splines_are_scipy_s() -> None:
    """Paths that stand still (one advancing point), or advance only 2 or 3 times in the arc
    basis (scipy's line and parabola), among ordinary ones: as ``keyed_metrics``."""
    rng = np.random.default_rng(7)
    still = np.full((30, 2), 50.0)
    two = np.repeat([[50.0, 50.0], [60.0, 52.0]], 15, axis=0)
    three = np.repeat([[50.0, 50.0], [60.0, 52.0], [61.0, 70.0]], 10, axis=0)
    plans = [still, two, three, lattice_path(rng, 30, 2, 0.2)]
    humans = [np.cumsum(rng.normal(0, 2, (n, 2)), 0) for n in (25, 30, 41, 52)]
    got = study_metrics("right", plans, humans)
    expected = keyed_metrics("right", plans, humans)
    for key in expected:
        np.testing.assert_array_equal(got[key], expected[key], err_msg=key)
    assert np.isnan(got["r2_time_right"][0])  # a plan that does not move has no R²
    at = [np.cumsum([0, *map(len, paths)]) for paths in (plans, humans)]
    _, done = kernels.pair_metrics(np.concatenate(plans), at[0], np.concatenate(humans), at[1],
                                   True)  # fmt: skip
    assert done.tolist() == [True, False, False, True]  # two went to scipy


def test_study_metrics_with_memos_resample_each_human_once_and_keep_the_bits() -> None:
    """A row after row of the same humans (one memo each) against plans of other lengths, some
    humans shorter and some longer than the plans, special splines on both sides: each call is
    ``keyed_metrics`` bit for bit, and a human is resampled once per point count and basis."""
    rng = np.random.default_rng(11)
    three = np.repeat([[50.0, 50.0], [60.0, 52.0], [61.0, 70.0]], 10, axis=0)
    humans = [np.cumsum(rng.normal(0, 2, (n, 2)), 0) for n in (25, 48, 67, 80)] + [three]
    memos: list[dict] = [{} for _ in humans]
    for length in (40, 62, 62, 90):
        plans = [lattice_path(rng, length, 2, 0.3) for _ in humans]
        plans[1] = np.repeat([[50.0, 50.0], [60.0, 52.0]], length // 2, axis=0)  # scipy's line
        got = study_metrics("left", plans, humans, memos=memos)
        expected = keyed_metrics("left", plans, humans)
        assert list(got) == list(expected)
        for key in expected:
            np.testing.assert_array_equal(got[key], expected[key], err_msg=(length, key))
    kept = [sorted(k[2:] for k in memo) for memo in memos]
    assert kept[0] == [(False, 40), (False, 62), (False, 90), (True, 40), (True, 62), (True, 90)]
    assert kept[3] == [(False, 80), (False, 90), (True, 80), (True, 90)]  # 80 served 40 and 62
    assert memos[4][("resampled human", "left", True, 40)] is None  # scipy's parabola, not kept


def test_study_metrics_refuses_what_the_metrics_refuse() -> None:
    with pytest.raises(InvalidArgumentError, match="not comparable"):
        study_metrics("left", [np.zeros((5, 2))], [np.zeros((5, 3))])
    with pytest.raises(InvalidArgumentError, match="2 plans but 1"):
        study_metrics("left", [np.zeros((5, 2))] * 2, [np.zeros((5, 2))])
    assert all(len(v) == 0 for v in study_metrics("3d", [], []).values())


def test_metric_kernels_python_twin_gives_the_same_bits() -> None:
    rng = np.random.default_rng(8)
    plans = [lattice_path(rng, 20, 3, 0.3) for _ in range(3)]
    humans = [np.cumsum(rng.normal(0, 2, (n, 3)), 0) for n in (15, 20, 160)]
    args = (
        np.concatenate(plans), np.cumsum([0, 20, 20, 20]),
        np.concatenate(humans), np.cumsum([0, 15, 20, 160]),
    )  # fmt: skip
    for arc in (False, True):
        got, done = kernels.pair_metrics(*args, arc)
        twin, twin_done = kernels.python_twin().pair_metrics(*args, arc)
        np.testing.assert_array_equal(got, twin)
        np.testing.assert_array_equal(done, twin_done)


def test_numpy_paths_take_the_oracles_themselves() -> None:
    """Inside ``compiled.numpy_paths()`` the study triangulates with ``triangulate`` and measures
    with ``keyed_metrics``: the oracles' own bits."""
    stereo = rectified_pair()
    left, right, _ = observed(stereo, 30, 0.4, seed=9)

    class Scene:
        calibration = stereo

    rng = np.random.default_rng(9)
    plans = [lattice_path(rng, 25, 2, 0.3) for _ in range(3)]
    humans = [np.cumsum(rng.normal(0, 2, (n, 2)), 0) for n in (20, 25, 40)]
    with compiled.numpy_paths():
        (points,) = triangulate_many([(left, right, Scene)], grid=1.0)  # type: ignore[list-item]
        got = study_metrics("left", plans, humans)
    expected, _ = triangulate_path(left[:, None], right[:, None], stereo, grid=1.0)
    np.testing.assert_array_equal(points, expected[:, 0])
    for key, column in keyed_metrics("left", plans, humans).items():
        np.testing.assert_array_equal(got[key], column)


def test_study_metrics_of_paths_not_finite_are_keyed_metrics_refusal() -> None:
    rng = np.random.default_rng(10)
    plans = [lattice_path(rng, 20, 2, 0.3) for _ in range(2)]
    humans = [np.cumsum(rng.normal(0, 2, (n, 2)), 0) for n in (30, 40)]
    humans[1][5] = np.nan
    with pytest.raises(InvalidArgumentError, match="NaN"):
        keyed_metrics("left", plans, humans)
    with pytest.raises(InvalidArgumentError, match="NaN"):
        study_metrics("left", plans, humans)
