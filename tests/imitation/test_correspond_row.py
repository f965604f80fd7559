"""A row of correspondences (one template, many tasks) equals ``correspond`` pair by pair, and
RANSAC without OpenCV's refinement keeps the same inliers."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from tests.factories import apply, similarity, task_scene, template_of, template_scene
from tpi_logs import compiled
from tpi_logs.errors import TpiError
from tpi_logs.imitation.correspond import correspond, matchable, verify_matches
from tpi_logs.imitation.correspond_row import correspond_row
from tpi_logs.imitation.select import scene_sides, score_pairs, score_template
from tpi_logs.template import Features, Role


def _drop_role(scene, role):
    features = {}
    for camera, f in scene.features.items():
        keep = f.roles != role
        features[camera] = Features(f.points[keep], f.descriptors[keep], f.roles[keep])
    return dataclasses.replace(scene, features=features)


def _moved_start(scene):
    return dataclasses.replace(scene, start={c: s.copy() for c, s in scene.start.items()})


@pytest.fixture(scope="module")
def row():
    rng = np.random.default_rng(11)
    base = template_scene(rng, targets=25, waypoints=6, background=15)
    tasks = [
        task_scene(base, rng, feature_map=similarity(a, s, t), start_map=similarity(a, s, t),
                   noise_px=0.7, drop=d)
        for a, s, t, d in [
            (0, 1, (0, 0), 0.0),
            (8, 1.05, (10, -4), 0.2),
            (-15, 0.9, (-20, 8), 0.5),
            (30, 1.2, (40, 30), 0.85),  # few matches: the weaker tiers
            (5, 1.0, (3, 3), 0.97),  # one or two target features left
        ]
    ]
    blind, no_shoulder = (_moved_start(tasks[n]) for n in (1, 2))
    blind.start["left"][-1] = np.nan  # the hand unseen at rest in the left camera
    no_shoulder.start["right"][0] = np.nan  # an anchor unseen: skipped, not an error
    tasks += [blind, no_shoulder, _drop_role(tasks[0], Role.WAYPOINT), template_scene(rng)]
    template = template_of(base, 5, 1)
    return template, tasks


def _same(got, want) -> None:
    if isinstance(want, TpiError):
        assert type(got) is type(want) and str(got) == str(want)
        return
    for field in ("template_points", "task_points", "roles", "template_index", "task_index",
                  "checked"):  # fmt: skip
        a, b = getattr(got, field), getattr(want, field)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), field
    for field in ("camera", "candidates", "rejected", "evidence", "problem"):
        assert getattr(got, field) == getattr(want, field), field


@pytest.mark.parametrize("templates_waypoints", [True, False])
def test_a_row_is_correspond_pair_by_pair_bit_for_bit(row, templates_waypoints) -> None:
    template, tasks = row
    scene = template.scene if templates_waypoints else _drop_role(template.scene, Role.WAYPOINT)
    assert compiled.ready(wait=True)
    tiers = set()
    for camera in ("left", "right"):
        t_side = matchable(scene, camera)
        k_sides = [matchable(k, camera) for k in tasks]
        got = correspond_row(scene, tasks, camera, t_side, k_sides, markers=template.marker_names)
        with compiled.numpy_paths():  # the row's own fallback: the loop of correspond
            plain = correspond_row(scene, tasks, camera, t_side, k_sides,
                                   markers=template.marker_names)  # fmt: skip
        for task, k_side, g, p in zip(tasks, k_sides, got, plain, strict=True):
            try:
                want = correspond(scene, task, camera, sides=(t_side, k_side),
                                  markers=template.marker_names)  # fmt: skip
                tiers.add(want.evidence)
            except TpiError as exc:
                want = exc
                tiers.add("error")
            _same(g, want)
            _same(p, want)
    assert {"features", "layout", "error"} <= tiers


def test_scores_of_a_row_are_the_scores_one_by_one(row) -> None:
    template, tasks = row
    assert compiled.ready(wait=True)
    t_sides = scene_sides(template.scene)
    sides = [(t_sides, scene_sides(k)) for k in tasks]
    got = score_pairs([(template, k) for k in tasks], sides=sides)
    for n, (task, g) in enumerate(zip(tasks, got, strict=True)):
        want = score_template(template, task, index=n)
        assert (g.score, g.problem) == (want.score, want.problem)
        assert list(g.cameras) == list(want.cameras)
        for camera, c in want.cameras.items():
            assert g.cameras[camera].bending_energy == c.bending_energy
            _same(g.cameras[camera].correspondence, c.correspondence)


@pytest.mark.parametrize("model", ["similarity", "affine"])
def test_ransac_without_refinement_keeps_the_refined_fits_inliers(model) -> None:
    rng = np.random.default_rng(4)
    estimate = cv2.estimateAffinePartial2D if model == "similarity" else cv2.estimateAffine2D
    for n in (3, 4, 8, 20, 60):
        for outliers in (0, 1, n // 3):
            src = rng.uniform(0, 320, (n, 2))
            shift = tuple(rng.uniform(-20, 20, 2))
            dst = apply(similarity(rng.uniform(-30, 30), rng.uniform(0.8, 1.2), shift), src)
            dst += rng.normal(0, 1.0, dst.shape)
            dst[:outliers] += rng.uniform(20, 80, (outliers, 2))
            mask = verify_matches(src, dst, model=model)
            _, refined = estimate(src.astype(np.float32), dst.astype(np.float32),
                                  method=cv2.RANSAC, ransacReprojThreshold=4.0, maxIters=2000,
                                  confidence=0.999, refineIters=10)  # fmt: skip
            np.testing.assert_array_equal(mask, refined.ravel().astype(bool))


def test_arguments_correspond_refuses_are_refused_per_pair_as_it_does(row) -> None:
    template, tasks = row
    assert compiled.ready(wait=True)
    t_side = matchable(template.scene, "left")
    k_sides = [matchable(k, "left") for k in tasks]
    got = correspond_row(template.scene, tasks, "left", t_side, k_sides, model="bogus")  # type: ignore[arg-type]
    for task, k_side, g in zip(tasks, k_sides, got, strict=True):
        with pytest.raises(TpiError) as want:
            correspond(template.scene, task, "left", sides=(t_side, k_side), model="bogus")  # type: ignore[arg-type]
        _same(g, want.value)
    right = [matchable(k, "right") for k in tasks]
    wrong = correspond_row(template.scene, tasks, "left", t_side, right)
    assert all(isinstance(g, TpiError) and "right" in str(g) for g in wrong)
