"""Correspondence (f_c): matches follow the true map, outliers and background are left out."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.factories import apply, rigid, similarity, stereo_scene, task_scene, template_scene
from tpi_logs.errors import NoTemplateError, TpiError
from tpi_logs.imitation.correspond import correspond, correspond_3d, distinct_pairs
from tpi_logs.template import CAMERAS, Features, Role, Scene


def _truth_error(corr, feature_map: np.ndarray) -> np.ndarray:
    """Distance of each verified pair's task point from the true image of its template point."""
    feats = corr.template_index >= 0
    return np.linalg.norm(
        corr.task_points[feats] - apply(feature_map, corr.template_points[feats]), axis=1
    )


@pytest.mark.parametrize("camera", CAMERAS)
def test_verified_pairs_follow_the_true_map_and_outliers_are_rejected(camera):
    rng = np.random.default_rng(1)
    template = template_scene(rng, targets=30, background=20)
    fmap = similarity(12, 1.1, (15, -8))
    task = task_scene(template, rng, feature_map=fmap, outliers=4)
    corr = correspond(template, task, camera)
    assert corr.rejected["background"] == 20
    assert corr.rejected["ransac"] >= 4
    assert corr.verified >= 24
    assert np.all(_truth_error(corr, fmap) < 2.0)
    # start pairs first: hand, then the shoulder anchor, unmoved in this task
    assert corr.roles[0] == Role.START and corr.roles[1] == Role.START
    np.testing.assert_allclose(corr.template_points[0], template.start[camera][3])
    np.testing.assert_allclose(corr.task_points[1], task.start[camera][0])
    assert not np.any(corr.roles == Role.BACKGROUND)
    assert corr.k == corr.verified + 2
    assert 0.8 < corr.inlier_ratio < 1.0


def test_without_geometric_verification_an_outlier_gets_in():
    rng = np.random.default_rng(2)
    template = template_scene(rng)
    fmap = similarity(-8, 0.95, (10, 5))
    task = task_scene(template, rng, feature_map=fmap, outliers=3)
    loose = correspond(template, task, "left", ransac_threshold=1e4)
    strict = correspond(template, task, "left")
    assert _truth_error(loose, fmap).max() > 20.0
    assert _truth_error(strict, fmap).max() < 2.0
    assert loose.rejected["ransac"] == 0 and strict.rejected["ransac"] >= 3


def test_background_never_steers_even_when_it_would_agree():
    rng = np.random.default_rng(3)
    template = template_scene(rng, targets=10, background=30)
    fmap = similarity(5, 1.0, (4, 4))
    task = task_scene(template, rng, feature_map=fmap, background_map=fmap)
    corr = correspond(template, task, "left")
    roles = template.features["left"].roles[corr.template_index[corr.template_index >= 0]]
    assert set(roles.tolist()) == {int(Role.TARGET)}
    assert corr.rejected["background"] == 30


def test_waypoint_features_may_move_independently_of_the_target():
    rng = np.random.default_rng(4)
    template = template_scene(rng, targets=20, waypoints=8, background=0)
    tmap, wmap = similarity(15, 1.0, (20, 0)), similarity(-10, 1.05, (-15, 25))
    task = task_scene(template, rng, feature_map=tmap, role_maps={Role.WAYPOINT: wmap})
    corr = correspond(template, task, "left")
    assert np.count_nonzero(corr.roles == Role.WAYPOINT) >= 7
    assert np.count_nonzero(corr.roles == Role.TARGET) >= 18
    wp = corr.roles == Role.WAYPOINT
    err = np.linalg.norm(corr.task_points[wp] - apply(wmap, corr.template_points[wp]), axis=1)
    assert err.max() < 2.0


def test_affine_model_keeps_sheared_scenes_that_similarity_rejects():
    rng = np.random.default_rng(5)
    template = template_scene(rng, targets=30, background=0)
    shear = np.array([[1.0, 0.35, -20.0], [0.0, 0.8, 30.0]])
    task = task_scene(template, rng, feature_map=shear)
    affine = correspond(template, task, "left", model="affine")
    sim = correspond(template, task, "left", model="similarity", min_pairs=1)
    assert affine.verified >= 28
    assert sim.verified < affine.verified - 5
    with pytest.raises(TpiError, match="unknown correspondence model"):
        correspond(template, task, "left", model="projective")  # type: ignore[arg-type]


def test_too_few_pairs_without_fallback_is_a_clear_error():
    rng = np.random.default_rng(6)
    template = template_scene(rng, targets=10, background=5)
    task = task_scene(template, rng, feature_map=similarity(0, 1, (0, 0)), drop=1.0)
    with pytest.raises(NoTemplateError, match=r"left: 2 control point pairs found .* at least 3"):
        correspond(template, task, "left", fallback=False)
    with pytest.raises(TpiError, match=r"1 control point pairs found"):
        correspond(template, task, "left", anchors=(), fallback=False)


def test_coincident_control_points_are_dropped():
    rng = np.random.default_rng(7)
    template = template_scene(rng, targets=12, background=0)
    f = template.features["left"]
    # a second feature 0.2 px from the first one, with its own distinct descriptor
    twin_desc = rng.uniform(0, 1, (1, 128)).astype(np.float32)
    twin = Features(
        np.vstack([f.points, f.points[:1] + 0.2]),
        np.vstack([f.descriptors, twin_desc]),
        np.append(f.roles, Role.TARGET).astype(np.uint8),
    )
    template = Scene(
        template.calibration, {**template.features, "left": twin}, template.start, template.start_3d
    )
    task = task_scene(template, rng, feature_map=similarity(3, 1, (5, 0)), noise_px=0.0)
    corr = correspond(template, task, "left")
    assert corr.rejected["duplicate"] == 1
    d = np.linalg.norm(corr.template_points[:, None] - corr.template_points[None], axis=2)
    assert d[~np.eye(corr.k, dtype=bool)].min() >= 1.0


def test_distinct_pairs_keeps_the_first_of_near_twins():
    a = np.array([[0.0, 0.0], [0.5, 0.0], [5.0, 5.0], [9.0, 9.0]])
    b = np.array([[1.0, 1.0], [20.0, 20.0], [1.3, 1.0], [30.0, 30.0]])
    np.testing.assert_array_equal(distinct_pairs(a, b, 1.0), [True, False, False, True])


def test_correspondence_is_deterministic():
    rng = np.random.default_rng(8)
    template = template_scene(rng)
    task = task_scene(template, rng, feature_map=similarity(20, 1.2, (0, 10)), outliers=5)
    a, b = correspond(template, task, "right"), correspond(template, task, "right")
    np.testing.assert_array_equal(a.task_points, b.task_points)
    assert a.rejected == b.rejected


@settings(max_examples=15, deadline=None)
@given(
    angle=st.floats(-30, 30),
    scale=st.floats(0.8, 1.25),
    dx=st.floats(-30, 30),
    dy=st.floats(-30, 30),
    seed=st.integers(0, 2**16),
)
def test_any_moderate_similarity_is_recovered(angle, scale, dx, dy, seed):
    rng = np.random.default_rng(seed)
    template = template_scene(rng, targets=15, background=10)
    fmap = similarity(angle, scale, (dx, dy))
    task = task_scene(template, rng, feature_map=fmap, outliers=2, drop=0.2)
    corr = correspond(template, task, "left")
    assert corr.verified >= 6
    assert np.all(_truth_error(corr, fmap) < 2.0)


def test_world_pairs_are_triangulated_and_follow_the_true_rigid_motion():
    rng = np.random.default_rng(9)
    n = 25
    xyz = np.column_stack(
        [rng.uniform(0.05, 0.25, n), rng.uniform(-0.12, 0.12, n), rng.uniform(0.7, 0.9, n)]
    )
    roles = np.full(n, Role.TARGET, dtype=np.uint8)
    roles[:5] = Role.BACKGROUND
    desc = rng.uniform(0, 1, (n, 128))
    start = np.array([[-0.25, -0.1, 0.8], [-0.2, 0.0, 0.75], [-0.15, 0.08, 0.7], [-0.1, 0.12, 0.7]])
    move = rigid(25, (0.02, 0.01, -0.03), centre=np.array([0.15, 0.0, 0.8]))
    template = stereo_scene(xyz, roles, desc, start, rng)
    moved = move(xyz)
    moved[5:8] += [0.06, -0.04, 0.05]  # three wrong but well-matching target features
    task = stereo_scene(moved, roles, desc, start, rng)
    corr = correspond_3d(template, task)
    assert corr.camera == "world"
    assert corr.template_points.shape[1] == 3
    assert corr.verified >= 15
    assert corr.rejected["background"] == 5
    assert corr.rejected["ransac"] == 3
    feats = corr.template_index >= 0
    err = np.linalg.norm(corr.task_points[feats] - move(corr.template_points[feats]), axis=1)
    assert err.max() < 2e-3  # metres: triangulation of exact projections
    np.testing.assert_allclose(corr.template_points[0], start[3])


def test_a_group_too_small_to_check_is_kept_but_not_counted_as_verified():
    rng = np.random.default_rng(10)
    template = template_scene(rng, targets=12, waypoints=2, background=0)
    task = task_scene(template, rng, feature_map=similarity(4, 1.0, (6, 2)))
    corr = correspond(template, task, "left")
    waypoint = corr.roles == Role.WAYPOINT
    assert np.count_nonzero(waypoint) == 2
    assert not corr.checked[waypoint].any()
    assert corr.verified == np.count_nonzero(corr.roles == Role.TARGET) >= 11
    assert corr.matched == corr.verified + 2
