"""Plans made by the real planner, logged headlessly and read back with rerun's reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.factories import reach_template
from tests.viewer.viewer_samples import Recording, by_step, read_rrd
from tpi_logs.errors import TpiError
from tpi_logs.imitation.adjust import Obstacle, Waypoint
from tpi_logs.imitation.plan import imitate
from tpi_logs.template import MARKERS
from tpi_logs.viewer import blueprint, save_rrd
from tpi_logs.viewer.plan import log_plan
from tpi_logs.vision.undistort import distort_points


def _rotate(points: np.ndarray, degrees: float, shift: tuple[float, ...]) -> np.ndarray:
    a = np.radians(degrees)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    centre = points.mean(0)
    return (points - centre) @ R.T + centre + np.asarray(shift)


def _image_problem():  # type: ignore[no-untyped-def]
    template = reach_template(steps=20)
    path = template.paths["left"]  # (20, 4, 2) px
    source = np.vstack([path[0, -1], path[-1, -1], template.scene.features["left"].points])
    target = _rotate(source, 8.0, (5.0, -3.0))
    return template, path, source, target


def test_image_plan_entities_timeline_and_metrics(tmp_path: Path) -> None:
    template, path, source, target = _image_problem()
    middle = imitate(path, source, target).path[10, -1]
    waypoints = [Waypoint(middle + np.array([6.0, 0.0]), tolerance=1.0)]
    obstacles = [Obstacle(np.array([0.0, 0.0]), radius=3.0)]
    options = {"waypoints": waypoints, "obstacles": obstacles}
    plan = imitate(path, source, target, **options)
    history = plan.routes
    assert plan.ipa_iterations >= 1 and len(history) == plan.ipa_iterations + 1
    stamps = template.stamps + 10_000_000_000  # planned stamps, later than the template's

    def build(rec):  # type: ignore[no-untyped-def]
        log_plan(
            rec,
            plan,
            camera="left",
            stamps=stamps,
            template_path=path,
            names=MARKERS,
            waypoints=waypoints,
            obstacles=obstacles,
            iterations=history,
            metrics={"apd": 1.5, "msd": 2.0, "r2": 0.99},
            calibration=template.scene.calibration.left,
        )
        return blueprint(cameras=("left",), plan_spaces=("plan/left",), facts=("facts/left",))

    rec = read_rrd(save_rrd(tmp_path / "plan.rrd", build))
    for kind in ("template", "mapped", "route"):
        for marker in MARKERS:
            assert rec.entities[f"/plan/left/{kind}/{marker}"].static
    for entity in ("control_pairs", "control_pairs/template", "waypoints", "obstacles"):
        assert rec.entities[f"/plan/left/{entity}"].static
    assert {f"/plan/left/ipa/{i}" for i in range(len(history))} <= set(rec.entities)
    # every step on the timeline, at exactly the planned stamps
    assert rec.frames("/plan/left/step/route") == list(range(20))
    assert rec.frames("/plan/left/cloud", "stamp") == stamps.tolist()
    # each step's cloud holds exactly the planner's candidates (all four markers)
    logged = [len(row) for row in rec.entities["/plan/left/cloud"].values["Points2D:positions"]]
    assert logged == [len(c) for c in plan.cloud.steps()]
    assert logged == plan.cloud.valid.sum(axis=(1, 2)).tolist()
    # the routed points are the plan's path
    route = rec.entities["/plan/left/step/route"].values["Points2D:positions"]
    np.testing.assert_allclose(np.array(route), plan.path, atol=1e-4)
    # the plan's own numbers and the given metrics as one facts table (not flat time series)
    facts = rec.entities["/facts/left"]
    assert facts.static
    text = facts.values["TextDocument:text"][0][0]
    assert f"| control pairs | {len(source) + plan.ipa_iterations} |" in text
    assert f"| bending energy | {plan.bending_energy:.4f} |" in text
    assert f"| IPA iterations | {plan.ipa_iterations} (converged: {plan.converged}) |" in text
    assert "| r2 | 0.990 |" in text and "| apd | 1.50 |" in text
    assert not any(e.startswith("/metrics") for e in rec.entities)
    assert "/viewport" in rec.blueprint_entities
    assert ("2D", "plan/left") in rec.views
    _check_on_image(rec, template.scene.calibration.left, plan, history, stamps)


def _close(logged: object, expected: np.ndarray) -> None:
    np.testing.assert_allclose(np.array(logged), expected, atol=1e-3)


def _check_on_image(rec: Recording, cal, plan, history, stamps) -> None:  # type: ignore[no-untyped-def]
    """The plan on the raw frames: ``distort_points`` of its numbers, at the planned stamps."""
    root = "/world/rig/left/plan"
    raw, raw_mapped = distort_points(plan.path, cal), distort_points(plan.mapped, cal)
    assert np.abs(raw - plan.path).max() > 1.0  # the lens distortion is not negligible here
    for index, marker in enumerate(MARKERS):
        _close(rec.entities[f"{root}/route/{marker}"].values["LineStrips2D:strips"][0][0],
               raw[:, index])  # fmt: skip
        _close(rec.entities[f"{root}/mapped/{marker}"].values["LineStrips2D:strips"][0][0],
               raw_mapped[:, index])  # fmt: skip
    route = by_step(rec, f"{root}/step/route", "stamp")
    assert sorted(route) == stamps.tolist()
    for step, stamp in enumerate(stamps):
        _close(route[int(stamp)], raw[step])
    clouds = by_step(rec, f"{root}/cloud")
    for step, cloud in enumerate(plan.cloud.steps()):
        _close(clouds[step], distort_points(cloud, cal))
    control = rec.entities[f"{root}/control_points"].values["Points2D:positions"][0]
    _close(control, distort_points(plan.control_target, cal))
    for iteration, adjusted in enumerate(history):
        hand = rec.entities[f"{root}/ipa/{iteration}"].values["LineStrips2D:strips"][0][-1]
        _close(hand, distort_points(adjusted[:, -1], cal))
    assert ("2D", "world/rig/left") in rec.views  # the camera view holds world/rig/left/**


def test_world_plan(tmp_path: Path) -> None:
    template = reach_template(steps=15)
    source = np.vstack(
        [
            template.path_3d[0, -1],
            template.path_3d[-1, -1],
            template.path_3d[-1, 0],
            [0.0, 0.05, 0.45],
            [0.05, -0.03, 0.38],
        ]
    )
    target = source + np.array([0.01, 0.0, -0.02])
    plan = imitate(template.path_3d, source, target, radius=0.002, grid=0.001)
    rec = read_rrd(
        save_rrd(
            tmp_path / "w.rrd",
            lambda rec: (log_plan(rec, plan, camera=None, stamps=template.stamps), blueprint())[1],
        )
    )
    assert rec.entities["/world/plan/route/hand"].static
    positions = rec.entities["/world/plan/step/route"].values["Points3D:positions"]
    np.testing.assert_allclose(np.array(positions), plan.path, atol=1e-6)
    assert rec.frames("/world/plan/cloud", "stamp") == template.stamps.tolist()


def test_stamps_must_match_the_plan(tmp_path: Path) -> None:
    _, path, source, target = _image_problem()
    plan = imitate(path, source, target)
    with pytest.raises(TpiError, match="20 steps but 3 stamps"):
        save_rrd(
            tmp_path / "p.rrd",
            lambda rec: (log_plan(rec, plan, camera="left", stamps=np.arange(3)), blueprint())[1],
        )
    assert not (tmp_path / "p.rrd").exists()
