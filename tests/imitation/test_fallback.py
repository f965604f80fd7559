"""Plans from weaker evidence: relaxed matches, the scene layout, the start pairs — each marked."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tests.factories import apply, similarity, task_scene, template_of, template_scene
from tpi_logs.errors import NoTemplateError
from tpi_logs.imitation.correspond import CONFIDENCE, EVIDENCE, correspond
from tpi_logs.imitation.plan import imitate
from tpi_logs.imitation.select import fusion_weights, score_templates
from tpi_logs.template import Role

SHIFT = similarity(0, 1, (25, -10))


def _truth_error(corr, feature_map: np.ndarray) -> np.ndarray:
    feats = corr.template_index >= 0
    return np.linalg.norm(
        corr.task_points[feats] - apply(feature_map, corr.template_points[feats]), axis=1
    )


def test_confidence_falls_with_the_evidence():
    values = [CONFIDENCE[e] for e in EVIDENCE]
    assert all(1 >= a > b > 0 for a, b in itertools.pairwise(values))


def test_relaxed_matches_are_still_verified_by_the_true_map():
    """Descriptors too noisy for Lowe's 0.8 ratio and the mutual check: the relaxed tier finds
    matches, RANSAC keeps only those that follow the scene's one motion."""
    rng = np.random.default_rng(13)
    template = template_scene(rng, targets=30, background=5)
    fmap = similarity(8, 1.05, (20, -6))
    task = task_scene(template, rng, feature_map=fmap, descriptor_noise=0.6)
    with pytest.raises(NoTemplateError):
        correspond(template, task, "left", fallback=False)
    corr = correspond(template, task, "left")
    assert corr.evidence == "relaxed" and corr.confidence == CONFIDENCE["relaxed"]
    assert corr.verified >= 10
    assert np.all(_truth_error(corr, fmap) < 2.0)
    assert "control point pairs found" in corr.problem


def test_layout_pairs_each_roles_median_and_steer_the_plan_to_the_moved_target():
    """Descriptors that match nothing: the target's median feature position pairs the two
    scenes. The plan then ends where the target moved; from the start pairs alone it would not."""
    rng = np.random.default_rng(3)
    template = template_scene(rng, targets=30, background=10)
    task = task_scene(template, rng, feature_map=SHIFT, descriptor_noise=3.0, noise_px=0.0)
    corr = correspond(template, task, "left")
    assert corr.evidence == "layout" and corr.matched == 0
    target = corr.roles == Role.TARGET
    assert target.sum() == 1
    f = template.features["left"]
    median = np.median(f.points[f.roles == Role.TARGET], axis=0)
    np.testing.assert_allclose(corr.template_points[target][0], median)
    np.testing.assert_allclose(corr.task_points[target][0], apply(SHIFT, median[None])[0])

    path = template_of(template, 1).paths["left"][:, -1]
    goal = apply(SHIFT, path[-1:])[0]
    layout = imitate(path, corr.template_points, corr.task_points)
    start_only = imitate(path, corr.template_points[~target], corr.task_points[~target])
    assert np.linalg.norm(layout.path[-1] - goal) < 3.0
    assert np.linalg.norm(start_only.path[-1] - goal) > 15.0


def test_a_scene_without_steering_features_rests_on_the_start_pairs():
    rng = np.random.default_rng(6)
    template = template_scene(rng, targets=10, background=5)
    task = task_scene(template, rng, feature_map=SHIFT, drop=1.0)
    corr = correspond(template, task, "left")
    assert corr.evidence == "start" and corr.k == 2
    assert corr.confidence == CONFIDENCE["start"]
    assert np.all(corr.roles == Role.START)


def test_verified_evidence_ranks_before_a_label_match_on_the_layout():
    rng = np.random.default_rng(21)
    scene = template_scene(rng, targets=30, background=5)
    task = task_scene(scene, rng, feature_map=SHIFT)
    matching = template_of(scene, experiment=1)
    stranger = template_of(task_scene(scene, rng, feature_map=SHIFT, descriptor_noise=3.0), 2)
    ranked = score_templates([stranger, matching], task, experiment=2)
    assert [s.template.labels.experiment for s in ranked] == [1, 2]
    assert [s.evidence for s in ranked] == ["features", "layout"]
    assert ranked[1].label_match and ranked[1].score > ranked[0].score  # the label bonus


def test_fusion_weights_are_equal_when_no_template_has_a_score():
    rng = np.random.default_rng(4)
    scene = template_scene(rng, targets=10, background=0)
    task = task_scene(scene, rng, feature_map=SHIFT, descriptor_noise=3.0)
    scores = score_templates([template_of(scene, 1), template_of(scene, 1, subject=2)], task)
    assert [s.score for s in scores] == [0.0, 0.0]
    assert fusion_weights(scores) == [1.0, 1.0]
