"""A ZED's side-by-side stereo topic is split into the left and right cameras on every command.

The ZED wrapper also publishes ``.../stereo/image_rect_color``, both cameras in one frame, left
camera on the left. Logs of only that topic and the two CameraInfo (whose width is the half
frame's) are written here by rosbags' ROS 2 writer and mcap's writer, each frame the sample's
left and right frames concatenated (bgra8). Ingest must give the template of the sample frames
it joins (the demonstration's first 30) to 0.01 px (as the ZED rows of ``test_rigs.py``),
``plan --task`` must take the task rewritten so and copy its messages untouched (adding
``/tpi/plan/side_by_side/annotations``: the right camera's overlay moved by the half frame),
``info`` must say the frames are split and ``view --save`` must show both cameras' halves. An
odd width, a missing calibration and two side-by-side topics are one-line refusals;
``--side-by-side TOPIC`` (or ``[topics] side_by_side``) chooses on every command. ``--left`` and
``--right`` naming one topic stay refused.
"""

from __future__ import annotations

import copy
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from tests.commands import tpi
from tests.foreign import (
    CAMERA_INFO,
    COMPRESSED,
    IMAGE,
    ZED,
    Record,
    Source,
    _image_msg,
    build,
    calibrations,
    kalibr_camchain,
    rig_records,
    ros_yaml,
    write_log,
)
from tests.ingest.conftest import Short, deviation
from tests.viewer.viewer_samples import read_rrd
from tpi_logs.errors import LogError
from tpi_logs.ingest.discover import CAMERA_INFO as DISCOVER_INFO
from tpi_logs.ingest.discover import IMAGE as DISCOVER_IMAGE
from tpi_logs.ingest.discover import AmbiguousTopicsError, Overrides, discover
from tpi_logs.logs.read import TopicInfo
from tpi_logs.store import TemplateStore

NS = "/zed2i/zed_node"
SBS = f"{NS}/stereo/image_rect_color"
_RGB = replace(
    ZED,
    images={s: (replace(ZED.images[s][0], encoding="rgb8"),) for s in ("left", "right")},
    infos={s: f"{NS}/{s}/camera_info" for s in ("left", "right")},
)  # the sample's frames as pixels, CameraInfo where the ZED wrapper puts them


def side_by_side(
    source: Source,
    *,
    pairs: int | None = None,
    infos: bool = True,
    topics: tuple[str, ...] = (SBS,),
    crop: int = 0,
) -> list[Record]:
    """``source``'s stereo frames as one bgra8 frame each (left | right) on every topic of
    ``topics``, the first ``pairs`` only, with the ZED's CameraInfo (``infos``) and DemoInfo;
    ``crop`` columns cut off the right edge."""
    if pairs is not None:  # the records up to the pairs-th stereo frame only: cheap to rewrite
        frames = [r.log_ns for r in source.records if r.msgtype == COMPRESSED][: 2 * pairs]
        source = Source([r for r in source.records if r.log_ns <= frames[-1]], source.store)
    out, held, made = [], {}, 0
    for r in rig_records(source, _RGB):
        if r.msgtype == CAMERA_INFO and (not infos or (pairs is not None and made >= pairs)):
            continue
        if r.msgtype != IMAGE:
            out.append(r)
            continue
        held["left" if "/left/" in r.topic else "right"] = r
        if len(held) < 2 or (pairs is not None and made >= pairs):
            continue
        left, right = held.pop("left"), held.pop("right")
        both = np.hstack(
            [np.asarray(m.data).reshape(m.height, m.width, 3) for m in (left.msg, right.msg)]
        )
        both = both[:, : both.shape[1] - crop]
        header = copy.copy(left.msg.header)
        header.frame_id = "zed2i_left_camera_frame"
        for topic in topics:
            out.append(
                Record(topic, IMAGE, left.log_ns, _image_msg(source.store, header, both, "bgra8"))
            )
        made += 1
    return sorted(out, key=lambda r: r.log_ns)


@pytest.fixture(scope="module")
def logs(
    short: Short, short_task: Source, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    """The demonstration (its first 30 frames, ``short``) as a ROS 2 bag, the task (its first
    10 frames, ``short_task``) as a ROS 2 bag and its first 4 frames as an MCAP (mcap's
    writer)."""
    folder = tmp_path_factory.mktemp("sbs")
    task = short_task
    records = side_by_side(task)
    demo = short.source
    return {
        "demo": write_log(folder / "zed_sbs", side_by_side(demo), "ros2", demo.store),
        "task": write_log(folder / "task_sbs", records, "ros2", task.store),
        "task.mcap": write_log(
            folder / "task_sbs.mcap", side_by_side(task, pairs=4), "mcap", task.store
        ),
    }


def test_ingest_splits_the_frames_into_the_sample_template(logs, short: Short, tmp_path) -> None:
    original = short.template
    store = tmp_path / "s.sqlite"
    done = tpi("ingest", "--store", store, logs["demo"])
    assert done.returncode == 0, done.stdout
    with TemplateStore(store) as opened:
        (template,) = opened.load_all()
    assert template.scene.calibration.left.width == 320
    assert len(template.stamps) == len(original.stamps)
    assert deviation(template, original) <= 0.01
    assert np.nanmax(np.abs(template.path_3d - original.path_3d)) < 1e-6


@pytest.fixture(scope="module")
def planned(logs: dict[str, Path], store: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``plan --task`` of the side-by-side task (ROS 2 bag) from the sample's template."""
    out = tmp_path_factory.mktemp("planned") / "planned"
    done = tpi("plan", "--task", logs["task"], "--store", store, "--out", out)
    assert done.returncode == 0, done.stderr
    return out


def test_plan_takes_a_side_by_side_task_and_copies_it_untouched(logs, planned) -> None:
    out = planned
    with AnyReader([logs["task"]]) as given, AnyReader([out]) as planned:
        originals = [(c.topic, t, bytes(raw)) for c, t, raw in given.messages()]
        kept = [
            (c.topic, t, bytes(raw))
            for c, t, raw in planned.messages()
            if not c.topic.startswith("/tpi/plan")
        ]
        plan_topics = {c.topic for c in planned.connections if c.topic.startswith("/tpi/plan")}
    assert len(kept) == len(originals) == 10 + 2 * 10 + 1
    assert kept == originals  # every original message, byte for byte, in order
    assert {"/tpi/plan/path", "/tpi/plan/left/annotations", "/tpi/plan/right/annotations"} <= (
        plan_topics
    )


def _xy(shapes: list) -> list[np.ndarray]:
    """Each annotation's points (``PointsAnnotation``) or position (``CircleAnnotation``,
    ``TextAnnotation``) as an (n, 2) array."""
    out = []
    for shape in shapes:
        points = shape.points if hasattr(shape, "points") else [shape.position]
        out.append(np.array([(p.x, p.y) for p in points], dtype=float).reshape(-1, 2))
    return out


def test_plan_draws_both_cameras_on_the_side_by_side_frames(planned) -> None:
    """``/tpi/plan/side_by_side/annotations``: at each stamp the left camera's shapes as they
    are, then the right camera's moved right by the half frame, so Foxglove draws both in
    place on the one image topic there is."""
    topics = [f"/tpi/plan/{name}/annotations" for name in ("left", "right", "side_by_side")]
    decoded: dict[str, dict[int, object]] = {t: {} for t in topics}
    with AnyReader([planned]) as reader:
        (frame,) = [c for c in reader.connections if c.topic == SBS]
        _, _, raw = next(reader.messages([frame]))
        half = reader.deserialize(raw, frame.msgtype).width // 2  # the left half's width
        overlays = [c for c in reader.connections if c.topic in topics]
        for conn, stamp, raw in reader.messages(overlays):
            decoded[conn.topic][stamp] = reader.deserialize(raw, conn.msgtype)
    left, right, both = (decoded[t] for t in topics)
    assert half == 320 and len(both) > 1
    assert set(both) == set(left) == set(right)  # the per-camera channels' stamps
    shift = np.array([half, 0.0])
    for stamp, message in both.items():
        for kind in ("circles", "points", "labels"):
            lefts, rights = _xy(getattr(left[stamp], kind)), _xy(getattr(right[stamp], kind))
            drawn = _xy(getattr(message, kind))
            assert len(drawn) == len(lefts) + len(rights) > 0, kind
            for got, want in zip(drawn, lefts + [xy + shift for xy in rights], strict=True):
                np.testing.assert_array_equal(got, want)  # exactly: left as is, right + W/2
    texts = {stamp: [t.text for t in m.labels] for stamp, m in both.items()}
    assert all(len(set(t)) == 1 for t in texts.values())  # one step's label on each half
    assert any(np.any(xy[:, 0] > half) for xy in _xy(both[min(both)].points))


def test_view_of_the_planned_log_draws_each_cameras_overlay_not_the_side_by_side_one(
    planned, tmp_path
) -> None:
    """``view`` shows the split frames as two cameras with their own overlays; the overlay of
    the whole side-by-side frame has no camera there and is skipped, not drawn in 3-D."""
    rrd = tmp_path / "p.rrd"
    done = tpi("view", planned, "--save", rrd)
    assert done.returncode == 0, done.stderr
    assert "skipped /tpi/plan/side_by_side/annotations (image annotations of no left" in (
        " ".join(done.stdout.split())
    )
    entities = read_rrd(rrd).entities
    assert not [e for e in entities if "side_by_side" in e]
    with AnyReader([planned]) as reader:
        steps = {c.topic: c.msgcount for c in reader.connections}
    for camera in ("left", "right"):
        rows = entities[f"/world/rig/{camera}/plan/annotations/points"].rows
        assert rows == steps[f"/tpi/plan/{camera}/annotations"] > 1  # one per step


def test_info_says_the_frames_are_split(logs) -> None:
    done = tpi("info", logs["task.mcap"])
    assert done.returncode == 0, done.stdout
    text = " ".join(done.stdout.split())
    assert f"stereo frames: each {SBS} frame is split in halves (left half: left camera" in text
    assert "ingest will skip it: a task scene" in text
    facts = json.loads(tpi("info", "--json", logs["task.mcap"]).stdout)
    assert facts["side_by_side"] == SBS
    (row,) = [r for r in facts["topics"] if r["topic"] == SBS]
    assert row["use"].startswith("left and right images, each frame split in halves")


def test_view_saves_both_cameras_of_the_split_frames(logs, tmp_path) -> None:
    rrd = tmp_path / "v.rrd"
    done = tpi("view", logs["task.mcap"], "--save", rrd)
    assert done.returncode == 0, done.stderr
    assert "(left 4 frames, right 4 frames)" in done.stdout
    recording = read_rrd(rrd)
    for camera in ("left", "right"):
        image = recording.entities[f"/world/rig/{camera}/image"]
        assert image.rows == 4
        (size,) = {(f["width"], f["height"]) for (f,) in image.values["Image:format"]}
        assert size == (320, 240)  # a half frame
    assert recording.entities["/world/markers/hand"].rows > 0  # both halves' markers triangulate


def test_an_odd_width_is_one_line_naming_the_file_and_topic(demo, tmp_path) -> None:
    log = write_log(tmp_path / "odd", side_by_side(demo, pairs=3, crop=1), "ros2", demo.store)
    for args in (
        ["ingest", "--store", tmp_path / "s.db", log],
        ["view", log, "--save", tmp_path / "v.rrd"],
    ):
        done = tpi(*args)
        assert done.returncode == 1, args
        (line,) = [x for x in (done.stdout + done.stderr).splitlines() if "odd width" in x]
        assert f"{log}: {SBS}, frame at" in line
        assert "a 639x240 side-by-side frame has an odd width" in line
    assert not (tmp_path / "v.rrd").exists()


def test_no_camera_info_is_missing_calibration_unless_files_are_given(task, tmp_path) -> None:
    records = side_by_side(task, pairs=3, infos=False)
    log = write_log(tmp_path / "noinfo", records, "ros2", task.store)
    done = tpi("info", log)
    assert done.returncode == 1
    assert done.stdout.strip().splitlines()[-1] == (
        f"ingest would fail: missing calibration: no CameraInfo for the left camera ({SBS}); "
        "pass --calibration FILE (ROS camera_calibration YAML per camera, or a Kalibr camchain)"
    )
    cals = calibrations(side_by_side(task, pairs=1))  # the CameraInfo the log lacks
    files = []
    for side in ("left", "right"):
        files += ["--calibration", tmp_path / f"{side}.yaml"]
        (tmp_path / f"{side}.yaml").write_text(ros_yaml(cals[side], f"zed2i_{side}"))
    done = tpi("info", log, *files)
    assert done.returncode == 0, done.stdout
    assert "first 3 stereo pairs read" in done.stdout
    chain = tmp_path / "camchain.yaml"  # a camchain naming the one topic for both cameras
    chain.write_text(kalibr_camchain(cals["left"], cals["right"], [SBS, SBS], 0.12))
    done = tpi("info", log, "--calibration", chain)
    assert done.returncode == 0, done.stdout
    assert f"each {SBS} frame is split" in " ".join(done.stdout.split())


def test_two_side_by_side_topics_are_chosen_by_one_flag_on_every_command(
    task, store, tmp_path
) -> None:
    rear = "/rear/zed_node/stereo/image_rect_color"
    records = side_by_side(task, pairs=3, topics=(SBS, rear))
    log = write_log(tmp_path / "two.mcap", records, "mcap", task.store)
    runs = {
        "info": ["info", log],
        "ingest": ["ingest", "--store", tmp_path / "a.db", log],
        "plan": ["plan", "--task", log, "--store", store, "--out", tmp_path / "p.mcap"],
        "view": ["view", log, "--save", tmp_path / "v.rrd"],
    }
    for name, args in runs.items():
        done = tpi(*args)
        assert done.returncode == 1, name
        text = " ".join((done.stdout + done.stderr).split())
        assert (
            f"2 side-by-side image topics fit equally ({rear}, {SBS}); choose one with "
            f"--side-by-side {rear}" in text
        ), name
    config = tmp_path / "rear.toml"
    config.write_text(f'[topics]\nside_by_side = "{rear}"\n')
    done = tpi("info", log, "--config", config)
    assert done.returncode == 0, done.stdout
    assert f"each {rear} frame is split" in " ".join(done.stdout.split())
    done = tpi(*runs["view"], "--side-by-side", rear)  # the flag, parsed as on every command
    assert done.returncode == 0, (done.stdout, done.stderr)
    assert (tmp_path / "v.rrd").exists()


def _topics(**named: str) -> dict[str, TopicInfo]:
    return {name: TopicInfo(name, kind, 5) for name, kind in named.items()}


def test_a_left_right_pair_is_read_before_a_side_by_side_topic_unless_it_is_named() -> None:
    log = {
        f"{NS}/left/image_rect_color": DISCOVER_IMAGE,
        f"{NS}/right/image_rect_color": DISCOVER_IMAGE,
        SBS: DISCOVER_IMAGE,
        f"{NS}/stereo_raw/image_raw_color": DISCOVER_IMAGE,
        f"{NS}/left/camera_info": DISCOVER_INFO,
        f"{NS}/right/camera_info": DISCOVER_INFO,
        f"{NS}/left_raw/camera_info": DISCOVER_INFO,
        f"{NS}/right_raw/camera_info": DISCOVER_INFO,
    }
    path = Path("zed.mcap")
    found = discover(path, _topics(**log))
    assert found.side_by_side is None
    assert found.cameras["left"].image == f"{NS}/left/image_rect_color"
    raw = f"{NS}/stereo_raw/image_raw_color"
    named = discover(path, _topics(**log), Overrides(side_by_side=raw))
    assert named.side_by_side == raw
    assert named.cameras["right"].info == f"{NS}/right_raw/camera_info"  # raw frame, raw info
    alone = {k: v for k, v in log.items() if "/left/image" not in k and "/right/image" not in k}
    found = discover(path, _topics(**alone))  # rectified over raw, without a flag
    assert found.side_by_side == SBS
    assert found.cameras["left"].info == f"{NS}/left/camera_info"
    with pytest.raises(LogError, match=r"--side-by-side .* and --left/--right both name"):
        discover(
            path, _topics(**log), Overrides(side_by_side=SBS, left=f"{NS}/left/image_rect_color")
        )
    packed = {SBS: DISCOVER_IMAGE, f"{SBS}/compressed": "sensor_msgs/msg/CompressedImage"}
    assert discover(path, _topics(**packed)).side_by_side == SBS  # Image over CompressedImage
    packed = {f"{SBS}/compressed": "sensor_msgs/msg/CompressedImage"}
    assert discover(path, _topics(**packed)).side_by_side == f"{SBS}/compressed"
    two = {SBS: DISCOVER_IMAGE, "/rear/zed_node/stereo/image_rect_color": DISCOVER_IMAGE}
    with pytest.raises(AmbiguousTopicsError, match="2 side-by-side image topics fit equally"):
        discover(path, _topics(**two))


def test_left_and_right_naming_one_topic_is_one_line(demo: Source, tmp_path: Path) -> None:
    source = Source(demo.records[:20], demo.store)
    log = build(tmp_path / "zed.mcap", source, ZED)
    topic = "/zed2/zed_node/left/image_rect_color"
    ran = tpi("info", log, "--left", topic, "--right", topic)
    assert ran.returncode == 1
    assert ran.stdout.strip().splitlines()[-1] == (
        f"ingest would fail: --left and --right both name {topic}: a stereo pair is two image "
        "topics, one per camera"
    )


def test_left_and_right_naming_a_side_by_side_topic_points_to_the_flag(logs) -> None:
    ran = tpi("info", logs["task.mcap"], "--left", SBS, "--right", SBS)
    assert ran.returncode == 1
    assert (
        ran.stdout.strip()
        .splitlines()[-1]
        .endswith(
            "it looks like a side-by-side frame of both cameras: split it with "
            f"--side-by-side {SBS}"
        )
    )
