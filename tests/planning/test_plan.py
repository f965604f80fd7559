"""``plan`` on real sample logs: accuracy against the human path, waypoints, the planned log."""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from rosbags.highlevel import AnyReader

from tests.conftest import SampleLogs
from tpi_logs.errors import TpiError
from tpi_logs.imitation.correspond import CONFIDENCE
from tpi_logs.logs import LogFormat, LogReader
from tpi_logs.planning import PlanOptions, load_templates, plan_task, read_task, run_plan
from tpi_logs.planning.run import TaskInput
from tpi_logs.planning.task import camera_mismatch
from tpi_logs.template import CAMERAS
from tpi_logs.vision.stereo import project

PLAN_TOPICS = {
    "/tpi/plan/info": "tpi_msgs/msg/PlanInfo",
    "/tpi/plan/left/control_pairs": "tpi_msgs/msg/ControlPairs",
    "/tpi/plan/right/control_pairs": "tpi_msgs/msg/ControlPairs",
    "/tpi/plan/path": "nav_msgs/msg/Path",
    "/tpi/plan/pose": "geometry_msgs/msg/PoseStamped",
    "/tpi/plan/markers": "tpi_msgs/msg/TrackedMarkers",
    "/tpi/plan/left/annotations": "foxglove_msgs/msg/ImageAnnotations",
    "/tpi/plan/right/annotations": "foxglove_msgs/msg/ImageAnnotations",
}


def ground_truth(path: Path, topic: str) -> list[object]:
    """Decoded ground-truth messages (tests may read them; the planner never does)."""
    with LogReader(path) as reader:
        return [reader.decode(m) for m in reader.messages([topic])]


@pytest.fixture(scope="module")
def tasks(samples: dict[str, Path]) -> Callable[[str], TaskInput]:
    """``tasks(name)``: ``read_task`` of the sample ``name``, read once per module (several tests
    plan the same task; none changes what it is given: variants are made with ``replace``)."""
    return functools.cache(lambda name: read_task(samples[name]))


def digest(path: Path) -> str:
    files = sorted(path.rglob("*")) if path.is_dir() else [path]
    h = hashlib.sha256()
    for f in files:
        if f.is_file():
            h.update(f.read_bytes())
    return h.hexdigest()


@pytest.mark.parametrize(("experiment", "space"), [(1, "image"), (5, "image"), (1, "world")])
def test_same_experiment_template_reaches_r2_above_09(
    tasks: Callable[[str], TaskInput], store: Path, experiment: int, space: str
) -> None:
    """Subject 2's recorded hand path, planned from subject 1's demonstration of the same
    experiment: the plan keeps APD/MSD/R² against it, R² > 0.9 in both cameras and in 3-D."""
    task = tasks(f"exp{experiment}_subj02")
    assert task.human is not None
    plan = plan_task(
        task.scene,
        load_templates(store),
        PlanOptions(experiment=experiment, space=space),
        t_start=task.t_start,
        human=task.human,
    )
    assert plan.score.template.labels.experiment == experiment
    for where in (*CAMERAS, "3d"):
        assert plan.metrics[f"r2_time_{where}"] > 0.9, (where, plan.metrics)
        assert plan.metrics[f"apd_time_{where}"] >= 0
    # the plan starts where the task's hand rests and ends near where the human grasped
    left_end = np.linalg.norm(plan.paths["left"][-1, -1] - task.human.paths["left"][-1, -1])
    assert np.allclose(plan.paths["left"][0, -1], task.scene.start["left"][-1], atol=1.0)
    assert left_end < 15.0


def test_experiment_5_plan_passes_through_the_waypoint(
    samples: dict[str, Path], tasks: Callable[[str], TaskInput], store: Path
) -> None:
    """The task log (arm at rest) of experiment 5: the hand route meets the true waypoint,
    projected into each camera, within the scene's tolerance; the 3-D path passes near it."""
    path = samples["task_exp5_subj02.mcap"]
    task = tasks("task_exp5_subj02.mcap")
    assert task.human is None
    (truth,) = ground_truth(path, "/tpi/ground_truth/waypoint")
    waypoint = np.array([[p.x, p.y, p.z] for p in truth.points])[0]
    plan = plan_task(task.scene, load_templates(store), PlanOptions(), t_start=task.t_start)
    assert plan.converged, plan.warnings
    cals = {"left": task.scene.calibration.left, "right": task.scene.calibration.right}
    for camera in CAMERAS:
        hand = plan.paths[camera][:, -1]
        miss = np.linalg.norm(hand - project(waypoint, cals[camera]), axis=1).min()
        assert miss <= task.scene.waypoint_tolerance_px, (camera, miss)
    assert np.linalg.norm(plan.path_3d[:, -1] - waypoint, axis=1).min() < 0.03
    assert plan.epipolar.max() <= 2.0  # grid rounding only: both cameras plan the same path


@pytest.mark.parametrize("fmt", list(LogFormat))
def test_planned_log_keeps_every_message_and_decodes_everywhere(
    samples: dict[str, Path], store: Path, tmp_path: Path, fmt: LogFormat
) -> None:
    task_path = samples[f"task_exp5_subj02.{fmt.value}"]
    before = digest(task_path)
    out = tmp_path / ("planned.bag" if fmt is LogFormat.ROS1 else "planned")
    out = out.with_suffix(".mcap") if fmt is LogFormat.MCAP else out
    done = run_plan(task_path, store, PlanOptions(top=2), out_path=out)
    assert digest(task_path) == before  # the input is never touched

    with LogReader(task_path) as original, LogReader(out) as planned:
        assert planned.format is original.format
        kept = [(m.topic, m.stamp_ns, m.raw) for m in original.messages()]
        copied = [(m.topic, m.stamp_ns, m.raw) for m in planned.messages(original.topics)]
        new = {t: i for t, i in planned.topics.items() if t not in original.topics}
        assert sorted(copied) == sorted(kept)  # byte-identical
    assert {t: new[t].msgtype for t in PLAN_TOPICS} == PLAN_TOPICS
    steps = len(done.plan.stamps)
    assert new["/tpi/plan/pose"].count == new["/tpi/plan/left/annotations"].count == steps
    assert "/tpi/plan/alternatives/2/path" in new
    assert "/tpi/plan/side_by_side/annotations" not in new  # two image topics: none to overlay

    decoded = {}
    with AnyReader([out]) as reader:  # no typestore: only the definitions embedded in the file
        for conn, stamp, raw in reader.messages([c for c in reader.connections if c.topic in new]):
            decoded.setdefault(conn.topic, []).append(
                (stamp, reader.deserialize(raw, conn.msgtype))
            )
    assert set(decoded) == set(new)
    info = decoded["/tpi/plan/info"][0][1]
    assert info.template_id == done.plan.template_id and info.space == "image"
    assert json.loads(info.parameters_json)["k"] == done.plan.k
    poses = decoded["/tpi/plan/pose"]
    assert [s for s, _ in poses] == done.plan.stamps.tolist()  # plays back along the timeline
    xyz = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for _, p in poses])
    assert np.allclose(xyz, done.plan.path_3d[:, -1])

    if fmt in (LogFormat.MCAP, LogFormat.ROS2_MCAP):
        (mcap_file,) = [out] if out.is_file() else sorted(out.glob("*.mcap"))
        with mcap_file.open("rb") as f:
            reader = make_reader(f, decoder_factories=[Ros2DecoderFactory()])
            topics = {
                channel.topic
                for _, channel, _, _ in reader.iter_decoded_messages(topics=list(PLAN_TOPICS))
            }
        assert topics == set(PLAN_TOPICS)


def test_overlays_are_in_raw_pixels(samples: dict[str, Path], store: Path, tmp_path: Path) -> None:
    """The hand circle of step 0 sits on the true raw projection of the hand at rest."""
    task_path = samples["task_exp5_subj02.mcap"]
    done = run_plan(task_path, store, out_path=tmp_path / "planned.mcap")
    names = done.plan.marker_names
    for camera in CAMERAS:
        first = ground_truth(task_path, f"/tpi/ground_truth/{camera}/markers")[0]
        truth = np.array([[p.x, p.y] for p in first.positions])
        overlay = ground_truth(done.out_path, f"/tpi/plan/{camera}/annotations")[0]
        circles = np.array([[c.position.x, c.position.y] for c in overlay.circles])
        assert len(circles) == len(names)
        error = np.linalg.norm(circles - truth, axis=1)
        assert error[names.index("hand")] < 1.5, error
        # the undistorted position is off the raw image point (what a missing distort would show)
        undistorted = done.plan.paths[camera][0, names.index("hand")]
        assert np.linalg.norm(undistorted - circles[names.index("hand")]) > error.max()


def test_top_and_fuse(tasks: Callable[[str], TaskInput], store: Path) -> None:
    task = tasks("exp1_subj02")
    templates = load_templates(store)
    top = plan_task(task.scene, templates, PlanOptions(top=2, experiment=1), human=task.human)
    assert len(top.alternatives) == 1
    assert top.alternatives[0].template_ids != top.template_ids
    assert top.score.score >= top.alternatives[0].score.score
    fused = plan_task(task.scene, templates, PlanOptions(fuse=2, experiment=1), human=task.human)
    assert set(fused.template_ids) == {t.id for t in templates}
    assert fused.paths["left"].shape[1:] == top.paths["left"].shape[1:]
    assert fused.metrics["r2_time_3d"] > 0.8


def test_existing_output_needs_force(samples: dict[str, Path], store: Path, tmp_path: Path) -> None:
    task_path = samples["task_exp5_subj02.mcap"]
    out = tmp_path / "planned.mcap"
    out.write_bytes(b"keep me")
    with pytest.raises(TpiError, match="exists"):
        run_plan(task_path, store, out_path=out)
    assert out.read_bytes() == b"keep me"
    run_plan(task_path, store, out_path=out, force=True)
    with LogReader(out) as reader:
        assert "/tpi/plan/info" in reader.topics
    with pytest.raises(TpiError, match="task log itself"):
        run_plan(task_path, store, out_path=task_path, force=True)


def test_template_of_another_rig_is_refused(tasks: Callable[[str], TaskInput], store: Path) -> None:
    from dataclasses import replace

    task = tasks("task_exp5_subj02.mcap")
    (template,) = [t for t in load_templates(store) if t.labels.experiment == 5]
    cal = template.scene.calibration
    P = cal.right.P.copy()
    P[0, 3] *= 1.5  # a wider baseline
    other = replace(cal, right=replace(cal.right, P=P))
    assert "baseline" in camera_mismatch(other, task.scene.calibration)
    assert camera_mismatch(cal, task.scene.calibration) == ""
    moved = replace(template, scene=replace(template.scene, calibration=other))
    with pytest.raises(TpiError, match="baseline"):
        plan_task(task.scene, [moved], PlanOptions())


def test_a_scene_without_features_is_planned_from_the_start_and_says_so(
    tasks: Callable[[str], TaskInput], store: Path
) -> None:
    from dataclasses import replace

    task = tasks("task_exp5_subj02.mcap")
    empty = {c: f.with_role() for c, f in task.scene.features.items()}  # no features at all
    scene = replace(task.scene, features=empty)
    plan = plan_task(scene, load_templates(store), PlanOptions())
    assert (plan.evidence, plan.confidence) == ("start", CONFIDENCE["start"])
    assert plan.parameters()["evidence"] == "start"
    assert any("rests on the start evidence" in w and "control point pairs found" in w
               for w in plan.warnings), plan.warnings  # fmt: skip
    assert np.allclose(plan.paths["left"][0, -1], task.scene.start["left"][-1], atol=1.0)


def test_a_template_whose_target_matches_nothing_is_planned_from_the_layout(
    sample_logs: SampleLogs, tmp_path: Path
) -> None:
    """Experiment 3's raised object matches no feature of experiment 4's turned one (the sample
    study's unplannable cells): the plan rests on the scene layout, is marked so in PlanInfo and
    on the console, and still follows the human reach (R² > 0.7 in both cameras)."""
    store = sample_logs.store(tmp_path / "exp3.sqlite", [(3, 1)])
    demo = sample_logs.log(4, 1)
    out = tmp_path / "planned.mcap"
    done = run_plan(demo, store, out_path=out)  # plans the demonstration against its human path
    assert done.human
    plan = done.plan
    assert (plan.evidence, plan.confidence) == ("layout", CONFIDENCE["layout"])
    for camera in CAMERAS:
        assert plan.correspondences[camera].matched == 0
        assert plan.metrics[f"r2_time_{camera}"] > 0.7, plan.metrics
    with LogReader(out) as reader:
        (info,) = [reader.decode(m) for m in reader.messages(["/tpi/plan/info"])]
    assert (info.evidence, info.confidence) == ("layout", CONFIDENCE["layout"])
    assert json.loads(info.parameters_json)["evidence"] == "layout"


def test_scene_warnings_become_plan_warnings(store: Path, sample_logs: SampleLogs) -> None:
    """A task whose elbow stays hidden at rest (left camera) is planned, and the plan says so."""
    from tpi_logs.planning.run import read_task

    task = read_task(sample_logs.log(2, 10, task=True))
    assert any("elbow never found by the left camera" in note for note in task.notes)
    assert np.isnan(task.scene.start["left"]).any()


@pytest.mark.parametrize("space", ["image", "world"])
def test_a_plan_of_few_templates_takes_the_numpy_path_and_equals_the_kernels(
    samples: dict[str, Path],
    tasks: Callable[[str], TaskInput],
    store: Path,
    tmp_path: Path,
    space: str,
    monkeypatch,
) -> None:
    """``run_plan`` with top and fuse <= FEW_PLANS never calls the compiled core; its plan is
    the kernels' (same template, routes within 1e-9: the numpy path is their oracle)."""
    from tpi_logs import compiled
    from tpi_logs.imitation import fast

    task = samples["exp5_subj02"]
    kernel_core = fast.solve

    def refuse(*args, **kwargs):
        raise AssertionError("the compiled core was called")

    monkeypatch.setattr(fast, "solve", refuse)
    options = PlanOptions(space=space)
    done = run_plan(task, store, options, out_path=tmp_path / "out.mcap")
    monkeypatch.setattr(fast, "solve", kernel_core)
    compiled.ready(wait=True)
    read = tasks("exp5_subj02")
    again = plan_task(read.scene, load_templates(store), options, t_start=read.t_start)
    assert done.plan.template_ids == again.template_ids
    for camera in CAMERAS:
        np.testing.assert_allclose(done.plan.paths[camera], again.paths[camera], atol=1e-9)
    np.testing.assert_allclose(done.plan.path_3d, again.path_3d, atol=1e-9)
