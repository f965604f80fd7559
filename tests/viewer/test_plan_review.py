"""``plan --save-rrd`` and ``view`` of a planned log, on the committed experiment-5 sample logs.

The stores are ingested from the real demonstrations, the task planned by the real planner and
the recording read back with rerun's reader; nothing is mocked.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.conftest import SampleLogs
from tests.viewer.viewer_samples import by_step, read_rrd
from tpi_logs.planning import PlanOptions, PlanRun, run_plan
from tpi_logs.template import CAMERAS, MARKERS
from tpi_logs.viewer import blueprint, save_rrd
from tpi_logs.viewer.command import scene_builder
from tpi_logs.viewer.review import ipa_steps, log_world_plan_on_images, plan_builder
from tpi_logs.vision.undistort import distort_points

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
TASK = SAMPLES / "task_exp5_subj02.mcap"  # planned from exp 2, it needs IPA in both cameras
FUSED_TASK = SAMPLES / "task_exp5_subj01.mcap"  # its fused plan needs IPA in one camera


@pytest.fixture(scope="module")
def store(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sample_logs.store(
        tmp_path_factory.mktemp("store") / "templates.sqlite", [(5, 1), (5, 2)]
    )


@pytest.fixture(scope="module")
def planned(sample_logs: SampleLogs, tmp_path_factory: pytest.TempPathFactory) -> PlanRun:
    """The task planned from an experiment-2 template: a warp of matched features, whose plan
    IPA adjusts to the waypoint. (An experiment-5 template shows the task's own scene, its
    features moved rigidly, where ``displacement="auto"`` anchors the plan at the waypoint and
    IPA has nothing to do.)"""
    root = tmp_path_factory.mktemp("planned")
    store = sample_logs.store(root / "templates.sqlite", [(2, 1)])
    return run_plan(TASK, store, out_path=root / "task.planned.mcap")


def _strip(rec, entity: str) -> np.ndarray:  # type: ignore[no-untyped-def]
    column = next(c for c in rec.entities[entity].values if c.endswith(":strips"))
    return np.array(rec.entities[entity].values[column][0][0])


def test_plan_review_draws_the_plan_on_the_frames_with_each_ipa_step(
    planned: PlanRun, tmp_path: Path
) -> None:
    plan = planned.plan
    iterated = [c for c in CAMERAS if plan.plans[c].ipa_iterations > 0]
    assert iterated, "the experiment-5 task should need IPA in at least one camera"
    assert not plan.warnings  # every point triangulates: the 3-D path is drawn whole
    rec = read_rrd(save_rrd(tmp_path / "plan.rrd", plan_builder(planned)))
    assert {("2D", "world/rig/left"), ("2D", "world/rig/right"), ("3D", "world")} <= rec.views
    for camera in CAMERAS:
        cal = getattr(plan.calibration, camera)
        raw = distort_points(plan.paths[camera], cal)
        root = f"/world/rig/{camera}/plan"
        # the plan plays over the camera's frames: the same timeline, raw pixels
        assert rec.entities[f"/world/rig/{camera}/image"].times["stamp"]
        route = by_step(rec, f"{root}/step/route", "stamp")
        assert sorted(route) == plan.stamps.tolist()
        for step, stamp in enumerate(plan.stamps):
            np.testing.assert_allclose(route[int(stamp)], raw[step], atol=1e-3)
        np.testing.assert_allclose(_strip(rec, f"{root}/route/hand"), raw[:, -1], atol=1e-3)
        assert not any(e.startswith(f"{root}/annotations") for e in rec.entities)  # drawn once
    for camera in iterated:
        history = ipa_steps(plan, camera)
        made = plan.plans[camera]
        assert len(history) == made.ipa_iterations + 1
        np.testing.assert_allclose(history[-1], made.path)
        assert not np.allclose(history[0], made.path)  # the adjustment moved the plan
        cal = getattr(plan.calibration, camera)
        for i, adjusted in enumerate(history):
            assert f"/plan/{camera}/ipa/{i}" in rec.entities
            hand = rec.entities[f"/world/rig/{camera}/plan/ipa/{i}"].values["LineStrips2D:strips"]
            expected = distort_points(adjusted[:, -1], cal)
            np.testing.assert_allclose(np.array(hand[0][-1]), expected, atol=1e-3)
    # the planned 3-D hand path in the 3-D view
    np.testing.assert_allclose(_strip(rec, "/world/plan/path"), plan.path_3d[:, -1], atol=1e-6)


def test_view_of_the_planned_log_shows_its_overlays_and_3d_path(
    planned: PlanRun, tmp_path: Path
) -> None:
    lines: list[str] = []
    rrd = save_rrd(tmp_path / "view.rrd", scene_builder([planned.out_path], None, lines.append))
    rec = read_rrd(rrd)
    plan = planned.plan
    assert {("2D", "world/rig/left"), ("3D", "world")} <= rec.views
    for camera in CAMERAS:
        root = f"/world/rig/{camera}/plan/annotations"
        assert rec.frames(f"{root}/lines", "stamp") == plan.stamps.tolist()
        # the Foxglove overlays are raw pixels already: one strip per marker, the hand's last
        strips = rec.entities[f"{root}/lines"].values["LineStrips2D:strips"][0]
        raw = distort_points(plan.paths[camera], getattr(plan.calibration, camera))
        assert len(strips) == len(MARKERS)
        np.testing.assert_allclose(np.array(strips[-1]), raw[:, -1], atol=1e-3)
    np.testing.assert_allclose(_strip(rec, "/world/plan/path"), plan.path_3d[:, -1], atol=1e-6)
    assert len(rec.frames("/world/plan/pose", "stamp")) == len(plan.stamps)


def test_world_space_plan_is_projected_onto_both_frames(store: Path, tmp_path: Path) -> None:
    run = run_plan(TASK, store, PlanOptions(space="world"), out_path=tmp_path / "w.mcap")
    plan = run.plan

    def build(rec):  # type: ignore[no-untyped-def]  # the plan alone: no replay of the log
        log_world_plan_on_images(rec, plan, [])
        return blueprint()

    rec = read_rrd(save_rrd(tmp_path / "w.rrd", build))
    for camera in CAMERAS:
        raw = distort_points(plan.paths[camera], getattr(plan.calibration, camera))
        root = f"/world/rig/{camera}/plan"
        np.testing.assert_allclose(_strip(rec, f"{root}/route/hand"), raw[:, -1], atol=1e-3)
        clouds = [len(c) for c in rec.entities[f"{root}/cloud"].values["Points2D:positions"]]
        assert len(clouds) == len(plan.stamps) and min(clouds) > 0
        assert f"{root}/control_points" in rec.entities


def test_ipa_steps_of_a_fused_plan_are_recorded(store: Path, tmp_path: Path) -> None:
    run = run_plan(FUSED_TASK, store, PlanOptions(fuse=2), out_path=tmp_path / "f.mcap")
    plan = run.plan
    assert len(plan.template_ids) == 2
    for camera in CAMERAS:
        made = plan.plans[camera]
        history = ipa_steps(plan, camera)
        assert len(history) == (made.ipa_iterations + 1 if made.ipa_iterations else 0)
        if history:
            np.testing.assert_allclose(history[-1], made.path)
            assert not np.allclose(history[0], made.path)
    assert any(p.ipa_iterations for p in plan.plans.values())
