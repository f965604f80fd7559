"""Template selection: the template of the task's own layout ranks first, decoys below it."""

from __future__ import annotations

import numpy as np
import pytest

from tests.factories import similarity, task_scene, template_of, template_scene
from tpi_logs.imitation.correspond import correspond
from tpi_logs.imitation.select import layout_bending, score_templates
from tpi_logs.template import Features, Scene

MOVE = similarity(10, 1.05, (12, -6))
SAME = similarity(0, 1, (0, 0))


def _scrambled(scene: Scene, rng: np.random.Generator) -> Scene:
    """The same features (descriptors) at shuffled positions: similar look, different layout."""
    features = {
        c: Features(f.points[rng.permutation(len(f))], f.descriptors, f.roles)
        for c, f in scene.features.items()
    }
    return Scene(scene.calibration, features, scene.start, scene.start_3d)


@pytest.fixture(scope="module")
def setup():
    rng = np.random.default_rng(11)
    base = template_scene(rng, targets=30, background=20)
    task = task_scene(base, rng, feature_map=MOVE, start_map=MOVE, noise_px=0.5)
    templates = {
        # another demonstration of the task's own set-up
        "same": template_of(task_scene(base, rng, feature_map=SAME, noise_px=0.5), 1, 1),
        # the same objects, but most of them not seen: few matches
        "few": template_of(task_scene(base, rng, feature_map=SAME, drop=0.85), 2, 1),
        # the same objects, but the arm rests somewhere else: the warp must bend a lot
        "bent": template_of(
            task_scene(base, rng, feature_map=SAME, start_map=similarity(0, 1, (90, -50))), 3, 1
        ),
        # similar-looking features in another arrangement: few matches agree on one motion
        "scrambled": template_of(_scrambled(base, rng), 4, 1),
        # a different scene altogether: no matches at all
        "other": template_of(template_scene(rng), 5, 1),
    }
    return task, templates


def test_the_task_layout_ranks_first_and_every_decoy_loses_on_its_own_term(setup):
    task, templates = setup
    names = list(templates)
    ranking = score_templates(list(templates.values()), task)
    order = [names[s.index] for s in ranking]
    assert order[0] == "same"
    assert order[-1] == "other"
    by = {names[s.index]: s for s in ranking}
    # "other" matches nothing: it is still usable, from the scene layout, and ranks last
    other = by["other"].cameras["left"].correspondence
    assert by["other"].evidence == "layout" and "control point pairs found" in other.problem
    assert all(by[n].usable and by[n].evidence == "features" for n in ("same", "few", "bent"))
    same = by["same"].cameras["left"]
    assert by["few"].cameras["left"].match < same.match - 0.2
    assert by["bent"].cameras["left"].smoothness < same.smoothness - 0.2
    if by["scrambled"].usable:
        assert by["scrambled"].cameras["left"].inliers < 0.5
    assert by["same"].score > 0.6


def test_the_label_bonus_puts_the_asked_experiment_first(setup):
    task, templates = setup
    names = list(templates)
    ranking = score_templates(list(templates.values()), task, experiment=3)
    assert names[ranking[0].index] == "bent" and ranking[0].label_match
    assert names[ranking[1].index] == "same"
    # a label never makes an unusable template usable
    last = score_templates(list(templates.values()), task, experiment=5)
    assert names[last[-1].index] == "other" and last[-1].label_match


def test_ties_keep_the_input_order(setup):
    task, templates = setup
    same = templates["same"]
    ranking = score_templates([same, same, same], task)
    assert [s.index for s in ranking] == [0, 1, 2]
    assert len({s.score for s in ranking}) == 1


def test_layout_bending_ignores_noise_but_not_a_moved_start():
    rng = np.random.default_rng(12)
    base = template_scene(rng)
    noisy = task_scene(base, rng, feature_map=MOVE, start_map=MOVE, noise_px=1.0)
    moved = task_scene(base, rng, feature_map=MOVE, start_map=similarity(0, 1, (60, -40)))
    e_noise = layout_bending(correspond(base, noisy, "left"))
    e_moved = layout_bending(correspond(base, moved, "left"))
    assert e_noise < 0.01
    assert e_moved > 5 * e_noise and e_moved > 0.03
