"""The thin-plate spline warp: interpolation, affine reproduction, scipy agreement, fallbacks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.interpolate import RBFInterpolator

from tpi_logs.errors import TpiError
from tpi_logs.imitation import fit_warp, fit_warps

SETTINGS = settings(max_examples=30, deadline=None)


def spread_points(seed: int, k: int, d: int) -> np.ndarray:
    """k control points in a 300-unit box, no two closer than 5 units (affinely independent)."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 300, (k, d))
    gaps = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(k) * 1e9
    assume(gaps.min() > 5.0)
    return pts


def random_affine(seed: int, d: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    A = np.eye(d) + rng.normal(0, 0.3, (d, d))
    assume(abs(np.linalg.det(A)) > 0.2)
    return A, rng.uniform(-50, 50, d)


@SETTINGS
@given(seed=st.integers(0, 10**6), k=st.integers(4, 12), d=st.sampled_from([2, 3]))
def test_lambda_zero_interpolates_control_points(seed: int, k: int, d: int) -> None:
    src = spread_points(seed, k, d)
    dst = src + np.random.default_rng(seed + 1).normal(0, 15, src.shape)
    warp = fit_warp(src, dst)
    assert warp.kind == "tps"
    np.testing.assert_allclose(warp.apply(src), dst, atol=1e-8)
    if k > d + 1:  # with exactly d + 1 points the interpolant is affine and does not bend
        assert warp.bending_energy > 0
    else:
        assert warp.bending_energy < 1e-9


@SETTINGS
@given(seed=st.integers(0, 10**6), k=st.integers(4, 10), d=st.sampled_from([2, 3]))
def test_affine_task_gives_the_affine_map_and_zero_bending(seed: int, k: int, d: int) -> None:
    src = spread_points(seed, k, d)
    A, t = random_affine(seed + 7, d)
    warp = fit_warp(src, src @ A.T + t)
    query = np.random.default_rng(seed + 2).uniform(-100, 400, (50, d))
    np.testing.assert_allclose(warp.apply(query), query @ A.T + t, atol=1e-7)
    assert warp.bending_energy < 1e-9


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("kernel", ["thin_plate_spline", "linear"])
@pytest.mark.parametrize("lam", [0.0, 0.5, 50.0])
def test_agrees_with_scipy_rbf_interpolator(d: int, kernel: str, lam: float) -> None:
    rng = np.random.default_rng(d)
    src = rng.uniform(0, 300, (9, d))
    dst = src + rng.normal(0, 10, src.shape)
    query = rng.uniform(0, 300, (40, d))
    ours = fit_warp(src, dst, lam=lam, kernel=kernel).apply(query)
    theirs = RBFInterpolator(src, dst, kernel=kernel, degree=1, smoothing=lam)(query)
    np.testing.assert_allclose(ours, theirs, atol=1e-8)


def test_regularisation_trades_exactness_for_smoothness() -> None:
    rng = np.random.default_rng(3)
    src = rng.uniform(0, 300, (10, 2))
    dst = src + rng.normal(0, 10, src.shape)
    warps = [fit_warp(src, dst, lam=lam) for lam in (0.0, 1.0, 100.0, 1e4)]
    residuals = [np.abs(w.apply(src) - dst).max() for w in warps]
    energies = [w.bending_energy for w in warps]
    assert residuals[0] < 1e-9 and all(np.diff(residuals) > 0)
    assert all(np.diff(energies) < 0)


@SETTINGS
@given(seed=st.integers(0, 10**6), scale=st.floats(0.1, 10.0), angle=st.floats(-3.0, 3.0))
def test_2d_bending_energy_is_invariant_to_a_joint_similarity(
    seed: int, scale: float, angle: float
) -> None:
    src = spread_points(seed, 7, 2)
    dst = src + np.random.default_rng(seed).normal(0, 10, src.shape)
    c, s = np.cos(angle), np.sin(angle)
    R = scale * np.array([[c, -s], [s, c]])
    base = fit_warp(src, dst).bending_energy
    moved = fit_warp(src @ R.T + 5, dst @ R.T - 3).bending_energy
    assert moved == pytest.approx(base, rel=1e-6)


def test_batched_fit_equals_one_by_one_with_padding_and_fallbacks() -> None:
    rng = np.random.default_rng(4)
    problems = []
    for k in (3, 6, 9, 4):
        src = rng.uniform(0, 300, (k, 2))
        problems.append((src, src + rng.normal(0, 8, src.shape)))
    line = np.array([[0.0, 0.0], [10.0, 10.0], [20.0, 20.0]])
    problems.append((line, line * 2))  # collinear → similarity
    K = max(len(s) for s, _ in problems)
    src = np.zeros((len(problems), K, 2))
    dst = np.zeros_like(src)
    mask = np.zeros((len(problems), K), bool)
    for i, (s, t) in enumerate(problems):
        src[i, : len(s)], dst[i, : len(s)], mask[i, : len(s)] = s, t, True
    batch = fit_warps(src, dst, mask, lam=0.3)
    query = rng.uniform(0, 300, (len(problems), 30, 2))
    out = batch.apply(query)
    for i, (s, t) in enumerate(problems):
        one = fit_warp(s, t, lam=0.3)
        np.testing.assert_allclose(out[i], one.apply(query[i]), atol=1e-8)
        assert batch[i].kind == one.kind
        assert batch.bending_energy[i] == pytest.approx(one.bending_energy, abs=1e-12)
    assert batch.kinds[-1] == "similarity"


def test_duplicate_template_points_are_merged_with_a_warning() -> None:
    src = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 100.0], [100.0, 100.0], [100.0, 0.0]])
    dst = src + np.array([[0, 0], [5, 0], [0, 5], [3, 3], [7, 0.0]])
    warp = fit_warp(src, dst)
    assert warp.kind == "tps"
    assert any("merged 1 duplicate" in w for w in warp.warnings)
    np.testing.assert_allclose(warp.apply(src[[0, 2, 3]]), dst[[0, 2, 3]], atol=1e-9)
    np.testing.assert_allclose(warp.apply(src[1]), (dst[1] + dst[4]) / 2, atol=1e-9)


def test_collinear_points_fall_back_to_the_start_goal_similarity() -> None:
    src = np.array([[10.0, 10.0], [20.0, 20.0], [40.0, 40.0]])
    angle, scale = 0.4, 1.5
    c, s = np.cos(angle), np.sin(angle)
    R = scale * np.array([[c, -s], [s, c]])
    dst = src @ R.T + [3.0, -2.0]
    warp = fit_warp(src, dst)
    assert warp.kind == "similarity" and warp.warnings
    query = np.array([[0.0, 50.0], [-20.0, 7.0]])
    np.testing.assert_allclose(warp.apply(query), query @ R.T + [3.0, -2.0], atol=1e-9)


def test_coplanar_3d_points_fall_back_to_an_affine_map_that_keeps_the_normal() -> None:
    rng = np.random.default_rng(5)
    plane = np.column_stack([rng.uniform(0, 1, (6, 2)), np.zeros(6)])
    angle = 0.7
    c, s = np.cos(angle), np.sin(angle)
    R = (
        2.0
        * np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    )
    warp = fit_warp(plane, plane @ R.T + 1.0)
    assert warp.kind == "affine" and "rank 2" in warp.warnings[0]
    off_plane = np.array([[0.3, 0.2, 0.5], [0.0, 0.0, -1.0]])
    np.testing.assert_allclose(warp.apply(off_plane), off_plane @ R.T + 1.0, atol=1e-9)


def test_one_control_pair_is_a_translation() -> None:
    warp = fit_warp(np.array([[1.0, 2.0]]), np.array([[4.0, 6.0]]))
    assert warp.kind == "translation" and warp.bending_energy == 0.0
    np.testing.assert_allclose(warp.apply(np.array([[0.0, 0.0], [9.0, 9.0]])), [[3, 4], [12, 13]])


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_control_points_are_a_clear_error(bad: float) -> None:
    src = np.eye(3, 2) * 10
    dst = src.copy()
    dst[1, 0] = bad
    with pytest.raises(TpiError, match=r"pair 1 .*NaN or inf"):
        fit_warp(src, dst)


def test_mismatched_shapes_are_a_clear_error() -> None:
    with pytest.raises(TpiError, match="control points"):
        fit_warp(np.zeros((4, 2)), np.zeros((3, 2)))
