"""The hand rule: the path marker is ``hand`` wherever it sits in the marker set, for adjustment,
write-back, metrics and the console alike; a marker listed after the hand changes nothing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.conftest import SampleLogs
from tpi_logs.planning import PlanOptions, plan_task, read_task
from tpi_logs.planning.messages import path_messages
from tpi_logs.planning.task import TaskPlan, finite_max
from tpi_logs.template import CAMERAS, MARKERS, Scene, Template

HAND = MARKERS.index("hand")
TOOL_PX = np.array([25.0, -15.0])  # a tool held beside the hand, in every camera
TOOL_M = np.array([0.03, -0.02, 0.0])


def _with_tool(template: Template) -> Template:
    """The template with a fifth marker ``tool`` after the hand, moving with it."""

    def add(rows: np.ndarray, offset: np.ndarray) -> np.ndarray:
        return np.concatenate([rows, rows[..., HAND : HAND + 1, :] + offset], axis=-2)

    scene = dataclasses.replace(
        template.scene,
        start={c: add(template.scene.start[c], TOOL_PX) for c in CAMERAS},
        start_3d=add(template.scene.start_3d, TOOL_M),
    )
    error = template.reprojection_error
    return dataclasses.replace(
        template,
        scene=scene,
        marker_names=(*template.marker_names, "tool"),
        paths={c: add(template.paths[c], TOOL_PX) for c in CAMERAS},
        path_3d=add(template.path_3d, TOOL_M),
        reprojection_error=np.concatenate([error, error[:, HAND : HAND + 1]], axis=1),
    )


def _unseen_tool(scene: Scene) -> Scene:
    """The task scene with the tool not seen at rest (a NaN row: the warp places it)."""

    def add(rows: np.ndarray) -> np.ndarray:
        return np.concatenate([rows, np.full((1, rows.shape[1]), np.nan)])

    return dataclasses.replace(
        scene, start={c: add(scene.start[c]) for c in CAMERAS}, start_3d=add(scene.start_3d)
    )


@pytest.fixture(scope="module")
def plans(sample_logs: SampleLogs) -> tuple[TaskPlan, TaskPlan]:
    """The experiment-5 task (a waypoint) planned from the same template without and with a
    tool marker after the hand."""
    task = read_task(sample_logs.log(5, 1, task=True))
    template = sample_logs.template(5, 2)
    plain = plan_task(task.scene, [template], PlanOptions(), t_start=task.t_start)
    tooled = plan_task(
        _unseen_tool(task.scene), [_with_tool(template)], PlanOptions(), t_start=task.t_start
    )
    return plain, tooled


def test_ipa_adjusts_the_hand_not_the_last_marker(plans: tuple[TaskPlan, TaskPlan]) -> None:
    plain, tooled = plans
    assert plain.ipa_iterations > 0, "the waypoint task should need IPA"
    assert (plain.hand, tooled.hand) == (HAND, HAND)
    for camera in CAMERAS:
        np.testing.assert_allclose(
            tooled.paths[camera][:, HAND], plain.paths[camera][:, HAND], atol=1e-9
        )
        assert tooled.plans[camera].ipa_iterations == plain.plans[camera].ipa_iterations
        assert (
            tooled.plans[camera].waypoints_met.tolist()
            == plain.plans[camera].waypoints_met.tolist()
        )


def test_write_back_and_the_recorded_parameters_use_the_hand(
    plans: tuple[TaskPlan, TaskPlan],
) -> None:
    _, tooled = plans
    (path, *_poses) = path_messages(tooled, "stereo_left_optical")
    written = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                        for p in path.message.poses])  # fmt: skip
    finite = np.isfinite(tooled.path_3d[:, HAND]).all(1)
    np.testing.assert_allclose(written, tooled.path_3d[finite, HAND])
    epipolar = finite_max(tooled.epipolar[:, HAND])
    assert tooled.parameters()["epipolar_px_max"] == epipolar
