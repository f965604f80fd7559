"""One spelling per choice: the Literal types, their checks and the typed errors they raise."""

from __future__ import annotations

from typing import get_args

import numpy as np
import pytest

from tests.factories import template_scene
from tpi_logs import choices
from tpi_logs.errors import InvalidArgumentError, NoTemplateError, TpiError
from tpi_logs.evaluation.cases import StudyOptions
from tpi_logs.imitation.plan import imitate
from tpi_logs.metrics import path_metrics
from tpi_logs.planning.task import PlanOptions, plan_task
from tpi_logs.resample import resample
from tpi_logs.template import Scene


def test_each_choice_lists_its_literal_once() -> None:
    pairs = [
        (choices.Route, choices.ROUTES),
        (choices.Space, choices.SPACES),
        (choices.Basis, choices.BASES),
        (choices.MarkerSource, choices.MARKER_SOURCES),
        (choices.MetricSpace, choices.METRIC_SPACES),
        (choices.Metric, choices.METRICS),
        (choices.Method, choices.METHODS),
        (choices.Kernel, choices.KERNELS),
        (choices.Adjust, choices.ADJUSTS),
        (choices.Refine, choices.REFINES),
        (choices.Align, choices.ALIGNS),
    ]
    for literal, values in pairs:
        assert values == get_args(literal)
        assert len(set(values)) == len(values)


@pytest.mark.parametrize(
    ("call", "argument"),
    [
        (lambda: PlanOptions(route="single").check(), "route"),
        (lambda: PlanOptions(space="moon").check(), "space"),
        (lambda: PlanOptions(top=0).check(), "top"),
        (lambda: PlanOptions(radius=-1.0).check(), "radius"),
        (lambda: StudyOptions(route="single").check(), "route"),
        (lambda: path_metrics(np.zeros((3, 2)), np.zeros((3, 2)), basis="arclength"), "basis"),
        (lambda: resample(np.zeros((3, 2)), 5, basis="speed"), "basis"),
        (lambda: imitate(np.zeros((4, 2)), np.eye(2), np.eye(2), route="astar"), "route"),
        (lambda: imitate(np.zeros((4, 2)), np.eye(2), np.eye(2), refine="smooth"), "refine"),
    ],
)
def test_a_bad_choice_is_an_invalid_argument_named_without_a_flag(call, argument: str) -> None:
    with pytest.raises(InvalidArgumentError) as caught:
        call()
    assert isinstance(caught.value, ValueError) and isinstance(caught.value, TpiError)
    assert caught.value.argument == argument
    assert str(caught.value).startswith(argument) and "--" not in str(caught.value)


def test_an_empty_template_list_is_no_template_error() -> None:
    scene = template_scene(np.random.default_rng(0))  # any scene: refused before it is read
    assert isinstance(scene, Scene)
    with pytest.raises(NoTemplateError, match="store is empty"):
        plan_task(scene, [], PlanOptions())
