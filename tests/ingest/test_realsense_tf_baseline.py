"""RealSense logs whose infra2 CameraInfo lacks the baseline: it is taken from ``/tf_static``.

realsense-ros before 2.2.20 (PR #1242) published infra2's CameraInfo with ``P[0,3] = 0`` and the
baseline only in ``/tf_static`` (``camera_link`` -> ``camera_infraN_frame`` ->
``camera_infraN_optical_frame``, translations in metres, the optical frames turned by
RPY(-pi/2, 0, -pi/2)); 2.2.20 to 2.2.24 wrote ``P[0,3] = +fx * baseline``. The logs here are
the sample demonstration as such a driver would have published it, written by mcap's writer
and by rosbags' ROS 1 writer, ``/tf_static`` as the driver's one latched ``TFMessage``. The
infra pair is written rgb8 (a colour stand-in for a tracked mono pair: the calibration is read
the same way), so its template must be the sample log's own, which the same rig with the
baseline in its CameraInfo gives bit for bit.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tests.commands import tpi
from tests.foreign import (
    CAMERA_INFO,
    REALSENSE,
    Record,
    Rig,
    Source,
    first_frames,
    rig_records,
    write_log,
)
from tests.ingest.conftest import Short
from tests.viewer.viewer_samples import read_rrd
from tpi_logs.errors import LogError
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.ingest.config import config_from_options

RIG = REALSENSE.with_encoding("rgb8")
OPTICAL = (-0.5, 0.5, -0.5, 0.5)  # x, y, z, w of RPY(-pi/2, 0, -pi/2): body -> optical frame


def sample_baseline(source: Source) -> float:
    """The baseline (m) of the sample's right CameraInfo."""
    info = next(r.msg for r in source.records if r.topic.endswith("right/camera_info"))
    P = np.array(info.p).reshape(3, 4)
    return float(-P[0, 3] / P[0, 0])


def tf_static(source: Source, baseline: float, frames: tuple[str, str] | None = None) -> Record:
    """The one latched ``/tf_static`` message of realsense-ros 2.2.x (ROS 1): infra1 at
    ``camera_link``'s origin, infra2 ``baseline`` m along -y (to the right), each optical frame
    below its body frame; ``frames`` renames the two optical frames."""
    types = source.store.types
    stamp = source.records[0].msg.header.stamp
    optical = frames or ("camera_infra1_optical_frame", "camera_infra2_optical_frame")

    def stamped(parent: str, child: str, xyz: tuple[float, ...], q: tuple[float, ...]) -> object:
        header = types["std_msgs/msg/Header"](stamp=stamp, frame_id=parent)
        transform = types["geometry_msgs/msg/Transform"](
            translation=types["geometry_msgs/msg/Vector3"](*xyz),
            rotation=types["geometry_msgs/msg/Quaternion"](*q),
        )
        return types["geometry_msgs/msg/TransformStamped"](header, child, transform)

    unit = (0.0, 0.0, 0.0, 1.0)
    transforms = [
        stamped("camera_link", "camera_infra1_frame", (0.0, 0.0, 0.0), unit),
        stamped("camera_infra1_frame", optical[0], (0.0, 0.0, 0.0), OPTICAL),
        stamped("camera_link", "camera_infra2_frame", (0.0, -baseline, 0.0), unit),
        stamped("camera_infra2_frame", optical[1], (0.0, 0.0, 0.0), OPTICAL),
    ]
    msg = types["tf2_msgs/msg/TFMessage"](transforms)
    return Record("/tf_static", "tf2_msgs/msg/TFMessage", source.records[0].log_ns, msg)


def realsense_log(
    path: Path, source: Source, rig: Rig, fmt: str = "mcap", tf: Record | None = None
) -> Path:
    """``source`` as the rig publishes it, with ``tf`` first (latched), written by mcap's or
    rosbags' writer."""
    records = rig_records(source, rig)
    return write_log(path, ([tf] if tf else []) + records, fmt, source.store)


@pytest.fixture
def reference(short: Short):  # type: ignore[no-untyped-def]
    """The template ingest makes of the sample's own log (``short``), which the rig with the
    baseline in its infra2 CameraInfo (2.3.0 and later) gives bit for bit: its rgb8 frames are
    the sample's decoded JPEG frames, its CameraInfo the sample's."""
    return short.template


def assert_same_template(template, reference) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_allclose(
        template.scene.calibration.right.P, reference.scene.calibration.right.P, rtol=1e-12
    )
    np.testing.assert_allclose(template.path_3d, reference.path_3d, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("fmt", ["mcap", "ros1"])
def test_a_zero_right_p03_takes_the_baseline_from_tf_static(fmt, short: Short, reference, tmp_path):
    baseline = sample_baseline(short.source)
    tf = tf_static(short.source, baseline)
    name = "rs.bag" if fmt == "ros1" else "rs.mcap"
    log = realsense_log(tmp_path / name, short.source, replace(RIG, baseline=0.0), fmt, tf)
    reading = read_log(log)
    template, _ = template_of(reading)
    assert_same_template(template, reference)
    (note,) = [n for n in reading.warnings if "/tf_static" in n.text]
    assert f"baseline {baseline:.6g} m taken from /tf_static" in note.text
    chain = "camera_infra1_optical_frame -> camera_infra1_frame -> camera_link -> "
    assert chain + "camera_infra2_frame -> camera_infra2_optical_frame" in note.text


def test_a_positive_right_p03_is_read_with_its_sign_turned_where_tf_static_agrees(
    short: Short, reference, tmp_path
):
    """realsense-ros 2.2.20 to 2.2.24: P[0,3] = +fx * baseline beside the same /tf_static."""
    tf = tf_static(short.source, sample_baseline(short.source))
    log = realsense_log(tmp_path / "rs.mcap", short.source, replace(RIG, baseline=-1.0), tf=tf)
    reading = read_log(log)
    assert_same_template(template_of(reading)[0], reference)
    assert any("2.2.20 to 2.2.24" in n.text for n in reading.warnings)


@pytest.mark.parametrize(
    ("factor", "tf", "problem"),
    [
        (0.0, None, "P[0,3] is 0, so the pair is not a rectified stereo pair (P[0,3] = -fx * "
                    "baseline), and no /tf_static transform between the cameras' frames"),
        (0.0, "unlinked", "/tf_static holds no transform between camera_infra1_optical_frame "
                          "and camera_infra2_optical_frame"),
        (0.0, "swapped", "puts the right camera 0.05 m to the left of the left one (left and "
                         "right swapped? try --left and --right the other way)"),
        (-1.0, "far", "but /tf_static puts it 0.1 m to the right of the left camera"),
        (-1.0, None, "either the cameras are named the other way round (try --left and --right "
                     "the other way), or the driver wrote the sign wrong (realsense-ros 2.2.20"),
    ],
)  # fmt: skip
def test_a_baseline_tf_static_cannot_give_is_refused_saying_why(
    factor, tf, problem, short: Short, tmp_path
):
    """Refused from the CameraInfo and ``/tf_static``, whatever the frames: a log of two."""
    source = first_frames(short.source, 2)
    frames = ("camera_infra1_optical_frame", "other_optical_frame") if tf == "unlinked" else None
    baseline = {"swapped": -0.05, "far": 0.1}.get(tf or "", sample_baseline(source))
    record = tf_static(source, baseline, frames) if tf else None
    rig = replace(RIG, baseline=factor)
    log = realsense_log(tmp_path / "rs.mcap", source, rig, tf=record)
    with pytest.raises(LogError) as refused:
        read_log(log)
    assert problem in str(refused.value)


def test_a_pair_calibrated_with_the_names_swapped_is_read_with_the_flags_swapped(
    short: Short, reference, tmp_path
):
    """A pair calibrated with the cameras named the other way round (the camera named right is
    the left one, its P[0,3] = +fx * baseline; the one named left has 0): refused with the hint
    to swap --left and --right, which then read it as the rig it is."""
    swapped = replace(
        RIG,
        images={"left": RIG.images["right"], "right": RIG.images["left"]},
        infos={"left": RIG.infos["right"], "right": RIG.infos["left"]},
    )
    baseline, records = sample_baseline(short.source), []
    for r in rig_records(short.source, swapped):
        if r.msgtype == CAMERA_INFO:  # relative to the camera named left: the physical right
            msg = copy.copy(r.msg)
            P = np.array(r.msg.p).reshape(3, 4)
            P[0, 3] = 0.0 if r.topic == RIG.infos["left"] else P[0, 0] * baseline
            msg.p = P.reshape(-1)
            r = Record(r.topic, r.msgtype, r.log_ns, msg)
        records.append(r)
    log = write_log(tmp_path / "named.mcap", records, "mcap", short.source.store)
    with pytest.raises(LogError, match="try --left and --right the other way"):
        read_log(log)
    left, right = swapped.images["left"][0].topic, swapped.images["right"][0].topic
    flags = config_from_options(None, left, right, "auto")  # the physical left camera's topic
    template = template_of(read_log(log, flags))[0]
    assert_same_template(template, reference)


@pytest.mark.slow
def test_info_ingest_plan_and_view_take_the_baseline_from_tf_static(
    short: Short, short_task: Source, store: Path, tmp_path
):
    baseline = sample_baseline(short.source)
    rig = replace(RIG, baseline=0.0)
    demo = realsense_log(
        tmp_path / "rs.mcap", short.source, rig, tf=tf_static(short.source, baseline)
    )
    task = realsense_log(
        tmp_path / "task.mcap", short_task, rig, tf=tf_static(short_task, baseline)
    )
    glance = first_frames(short.source, 2)  # the viewer's rig pose needs no more frames
    shown = realsense_log(tmp_path / "shown.mcap", glance, rig, tf=tf_static(glance, baseline))
    said = f"baseline {baseline:.6g} m taken from /tf_static"
    runs = {
        "info": ["info", demo],
        "ingest": ["ingest", "-v", "--store", tmp_path / "s.db", demo],
        "plan": ["plan", "--task", task, "--store", store, "--out", tmp_path / "planned.mcap"],
        "view": ["view", shown, "--save", tmp_path / "v.rrd"],
    }
    for name, args in runs.items():
        done = tpi(*args)
        text = " ".join((done.stdout + done.stderr).split())
        assert done.returncode == 0, (name, text)
        assert said in text, (name, text)
    rig_pose = read_rrd(tmp_path / "v.rrd").entities["/world/rig/right"]
    (translation,) = rig_pose.values["Transform3D:translation"]
    np.testing.assert_allclose(np.ravel(translation), [baseline, 0, 0], rtol=1e-6)  # float32
