"""Scoring with prepared scenes and batched layout warps equals the plain per-pair computation.

The oracles are the direct formulas: descriptor distances and Lowe/mutual matching from
``vision.stereo``, the near-twin rule and farthest-point sampling written as plain loops, and one
``fit_warp`` per correspondence.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.factories import similarity, task_scene, template_of, template_scene
from tpi_logs import compiled
from tpi_logs.imitation.correspond import (
    Correspondence,
    _distinct_pairs,
    correspond,
    distinct_pairs,
    match_descriptors,
    matchable,
)
from tpi_logs.imitation.correspond_kernels import distinct_mask, layout_rows
from tpi_logs.imitation.select import (
    _layout_rows,
    _spread,
    layout_bending,
    layout_bendings,
    scene_sides,
    score_pairs,
    score_template,
)
from tpi_logs.imitation.warp import fit_warp
from tpi_logs.vision.stereo import best_matches, descriptor_distances


@pytest.fixture(scope="module")
def scenes():
    rng = np.random.default_rng(5)
    base = template_scene(rng, targets=25, waypoints=6, background=15)
    tasks = [
        task_scene(
            base,
            rng,
            feature_map=similarity(a, s, t),
            start_map=similarity(a, s, t),
            noise_px=0.7,
            drop=d,
        )
        for a, s, t, d in [
            (0, 1, (0, 0), 0.0),
            (8, 1.05, (10, -4), 0.2),
            (-15, 0.9, (-20, 8), 0.5),
            (30, 1.2, (40, 30), 0.85),
        ]
    ]
    templates = [template_of(t, n % 5 + 1, 1) for n, t in enumerate(tasks)]
    templates.append(template_of(template_scene(rng), 5, 2))  # another scene: the layout tier
    return templates, tasks


def test_match_descriptors_is_lowe_and_mutual_on_the_distance_matrix():
    rng = np.random.default_rng(2)
    for n, m in [(0, 4), (4, 0), (1, 1), (5, 1), (12, 9), (30, 40)]:
        a = rng.normal(size=(n, 16)).astype(np.float32)
        b = np.concatenate(
            [
                a[: min(n, m)] + 0.05 * rng.normal(size=(min(n, m), 16)),
                rng.normal(size=(m - min(n, m), 16)),
            ]
        ).astype(np.float32)
        for ratio, mutual in [(0.8, True), (0.95, True), (0.8, False)]:
            got = match_descriptors(a, b, ratio=ratio, mutual=mutual)
            d = descriptor_distances(a, b)
            i_ratio, _ = best_matches(d, ratio=ratio, mutual=False)
            i, j = best_matches(d, ratio=ratio, mutual=mutual)
            np.testing.assert_array_equal(got.template_index, i)
            np.testing.assert_array_equal(got.task_index, j)
            np.testing.assert_array_equal(got.distance, d[i, j])
            assert got.ratio_rejected == n - len(i_ratio)
            assert got.mutual_rejected == len(i_ratio) - len(i)


def _distinct_loop(a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    keep = np.zeros(len(a), dtype=bool)
    for n in range(len(a)):
        near_a = np.linalg.norm(a[keep] - a[n], axis=1) < tol
        near_b = np.linalg.norm(b[keep] - b[n], axis=1) < tol
        keep[n] = not (near_a.any() or near_b.any())
    return keep


def _spread_loop(points: np.ndarray, n: int) -> np.ndarray:
    chosen = [int(np.argmax(np.linalg.norm(points - points.mean(0), axis=1)))]
    while len(chosen) < min(n, len(points)):
        gap = np.linalg.norm(points[:, None] - points[chosen][None], axis=2).min(1)
        chosen.append(int(np.argmax(gap)))
    return np.array(chosen)


def test_near_twins_and_spread_points_are_those_of_the_plain_loops():
    rng = np.random.default_rng(3)
    for k in [0, 1, 2, 7, 30]:
        for d in (2, 3):
            a = np.round(rng.uniform(0, 6, size=(k, d)), 1)  # on a grid: many exact twins
            b = a + np.round(rng.normal(0, 0.8, size=(k, d)), 1)
            for tol in (0.5, 1.0, 2.0):
                np.testing.assert_array_equal(distinct_pairs(a, b, tol), _distinct_loop(a, b, tol))
            if k:
                for n in (1, 4, 50):
                    np.testing.assert_array_equal(_spread(a, n), _spread_loop(a, n))


def test_prepared_scenes_and_batched_layout_warps_give_the_plain_scores_bit_for_bit(scenes):
    templates, tasks = scenes
    pairs = [(t, k) for t in templates for k in tasks]
    sides = {id(s): scene_sides(s) for s in [t.scene for t in templates] + tasks}
    batched = score_pairs(pairs, sides=[(sides[id(t.scene)], sides[id(k)]) for t, k in pairs])
    evidence = set()
    for n, ((template, task), got) in enumerate(zip(pairs, batched, strict=True)):
        want = score_template(template, task, index=n)
        assert (got.index, got.score, got.problem) == (want.index, want.score, want.problem)
        for camera, c in want.cameras.items():
            g = got.cameras[camera]
            corr = correspond(template.scene, task, camera, markers=template.marker_names)
            energy = fit_warp(*_layout_control(corr)).bending_energy
            assert g.bending_energy == c.bending_energy == layout_bending(corr) == energy
            for field in ("template_points", "task_points", "roles", "template_index", "checked"):
                np.testing.assert_array_equal(
                    getattr(g.correspondence, field), getattr(corr, field)
                )
            assert g.correspondence.rejected == corr.rejected
            evidence.add(corr.evidence)
    assert {"features", "layout"} <= evidence  # both the matched and the fallback tiers ran
    corrs = [c.correspondence for s in batched for c in s.cameras.values()]
    assert layout_bendings(corrs) == [layout_bending(c) for c in corrs]


def _layout_control(corr):
    """The layout warp's control pairs as ``select.layout_bending`` documents them."""
    rows = [np.flatnonzero(corr.template_index < 0)]
    for role in np.unique(corr.roles[corr.template_index >= 0]):
        group = np.flatnonzero((corr.template_index >= 0) & (corr.roles == role))
        rows.append(group[_spread_loop(corr.template_points[group], 4)])
    sel = np.concatenate(rows)
    return corr.template_points[sel], corr.task_points[sel]


def test_sides_of_another_camera_are_refused(scenes):
    templates, tasks = scenes
    left = matchable(tasks[0], "left")
    with pytest.raises(ValueError, match="sides of the left"):
        correspond(templates[0].scene, tasks[0], "right", sides=(left, left))


def test_compiled_near_twins_and_layout_rows_are_the_numpy_ones(scenes):
    """``correspond_kernels`` against the numpy code they replace once compiled: random points
    on a grid (exact twins and ties), and the layout rows of real correspondences."""
    compiled.ready(wait=True)
    rng = np.random.default_rng(11)
    for k in [1, 2, 7, 30, 90]:
        for d in (2, 3):
            a = np.round(rng.uniform(0, 6, size=(k, d)), 1)
            b = a + np.round(rng.normal(0, 0.8, size=(k, d)), 1)
            for tol in (0.5, 1.0, 2.0):
                want = _distinct_pairs(a, b, tol)
                np.testing.assert_array_equal(distinct_mask(a, b, tol), want)
                np.testing.assert_array_equal(distinct_pairs(a, b, tol), want)
            roles = rng.choice(np.array([1, 2, 7], np.uint8), size=k)
            index = np.where(rng.uniform(size=k) < 0.2, -1, np.arange(k)).astype(np.int64)
            corr = Correspondence("left", a, b, roles, index, index, np.zeros(k, bool))
            for per_role in (1, 4, 50):
                np.testing.assert_array_equal(
                    layout_rows(index, roles, a, per_role),
                    np.concatenate(
                        [np.flatnonzero(index < 0)]
                        + [
                            np.flatnonzero((index >= 0) & (roles == r))[
                                _spread(a[(index >= 0) & (roles == r)], per_role)
                            ]
                            for r in np.unique(roles[index >= 0])
                        ]
                    ),
                )
            np.testing.assert_array_equal(layout_rows(index, roles, a, 4), _layout_rows(corr))
    templates, tasks = scenes
    for template in templates:
        for task in tasks:
            corr = correspond(template.scene, task, "left", markers=template.marker_names)
            np.testing.assert_array_equal(
                layout_rows(corr.template_index, corr.roles, corr.template_points, 4),
                _layout_rows(corr),
            )
