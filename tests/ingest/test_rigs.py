"""Real rigs: ZED, RealSense, Kalibr-calibrated pairs, encodings, calibration files, 640x480,
fisheye lenses.

Each log is a sample-world log rewritten by ``tests/foreign.py`` (mcap's writer or rosbags' bag
writers, never ours): of the sample demonstration's first 30 frames (``short``) where the
assertion holds at any length, of the whole of it where it is held against the ground truth.
Ingest must give the template of the log it was rewritten from to 0.01 px (after rescaling where
the resolution differs), or the documented one-line refusal; a rig the committed sample cannot
show (a fisheye lens) is rendered natively by the sample world first. Where the rig itself
destroys information (a Bayer mosaic), the template is held against the sample world's ground
truth instead. ``plan`` must take the task log rewritten the same way (the task scene's first 10
frames, ``short_task``).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.commands import tpi
from tests.foreign import (
    KALIBR,
    REALSENSE,
    SAMPLES,
    STEREO,
    ZED,
    ZED_RECORD_ALL,
    Rig,
    Stream,
    build,
    calibrations,
    kalibr_camchain,
    rig_records,
    ros_yaml,
)
from tests.ingest.conftest import Native, Short, accuracy, assert_near_the_original, deviation
from tpi_logs.errors import LogError
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.ingest.config import config_from_options
from tpi_logs.ingest.run import INGESTED, ingest_paths
from tpi_logs.logs import decode
from tpi_logs.logs.read import LogReader
from tpi_logs.planning.run import run_plan
from tpi_logs.store import TemplateStore
from tpi_logs.template import CAMERAS, Template

NO_INFO = {"left": None, "right": None}


def ingest(log: Path, calibration=(), left=None, right=None) -> Template:
    config = config_from_options(None, left, right, "auto", calibration=calibration)
    return template_of(read_log(log, config))[0]


# -- rows whose frames hold the sample's own pixels: the same template to 0.01 px --------------

SAME_PIXELS = {
    "ZED bgra8": ZED,
    "ZED record-all (ros2 bag)": ZED_RECORD_ALL,
    "CameraInfo latched (once)": replace(ZED, info="once"),
}


@pytest.mark.parametrize("row", sorted(SAME_PIXELS))
def test_same_pixels_give_the_same_template(row, short: Short, rig_log):
    log = rig_log(SAME_PIXELS[row], "ros2" if "ros2" in row else "mcap")
    template = ingest(log)
    assert len(template.stamps) == len(short.template.stamps)
    assert deviation(template, short.template) <= 0.01


@pytest.mark.parametrize(
    "encoding",
    [
        "rgb8",
        "bgr8",
        "rgba8",
        "bgra8",
        "rgb16",
        "bgr16",
        "compressed:png",
        "compressed:rgb8; jpeg compressed bgr8",
        "compressed:jpeg",
    ],
)
def test_every_colour_encoding_decodes_to_the_sample_pixels(encoding, short_task, rig_log):
    """Bit-identical frames make a bit-identical template (ingest reads nothing else)."""
    task = short_task
    log = rig_log(STEREO.with_encoding(encoding), task=True)
    expected = [
        cv2.imdecode(np.frombuffer(bytes(r.msg.data), np.uint8), cv2.IMREAD_COLOR)[..., ::-1]
        for r in task.records
        if r.topic == "/stereo/left/image_raw/compressed"
    ]
    with LogReader(log) as reader:
        topic = next(t for t in reader.topics if t.startswith("/stereo/left/image"))
        got = [decode.image_rgb(reader.decode(m), topic) for m in reader.messages([topic])]
    assert len(got) == len(expected) == 10
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_zed_task_plans_without_flags(short_task, store, tmp_path):
    log = build(tmp_path / "task.mcap", short_task, ZED_RECORD_ALL)
    done = run_plan(log, store, out_path=tmp_path / "planned.mcap")
    assert done.out_path.exists()
    assert np.isfinite(done.plan.path_3d[:, -1]).all()


# -- Bayer (information lost: the ground truth), 640x480 (rescaled), fisheye (rendered natively)


BAYER_PX = 0.05
"""How much worse than the colour original a Bayer rig's template may be against the ground
truth (median px): a tenth of the paper's 0.5 px reading uncertainty. The mosaic samples red
and blue at every other pixel in each direction, so a 2-3 px marker disc's chroma edge is
interpolated over a 2 px pitch; no demosaicing restores it (OpenCV's bilinear, VNG and
edge-aware all measured 0.092-0.095 px against the original's 0.069)."""


def test_bayer_rggb8_is_held_against_the_ground_truth(demo, original, tmp_path):
    """Markers move by up to 0.22 px from the colour original's: the oracle is the ground truth.
    Measured: median 0.092 px (original 0.069), 95th percentile 0.39 px (0.43), 3-D median
    1.31 mm (0.70); the 3-D margin is what BAYER_PX of disparity in each camera makes at the
    template's median depth (z^2 / (f b) per px)."""
    template = ingest(build(tmp_path / "bayer.mcap", demo, STEREO.with_encoding("bayer_rggb8")))
    truth = SAMPLES / "exp1_subj01.mcap"  # the same cameras, the same scene
    assert_near_the_original(template, original, truth, BAYER_PX)


def test_a_640x480_rig_gives_the_template_scaled(short: Short, rig_log, tmp_path):
    """Nearest-neighbour 2x frames: the path is the sample's x2 (+0.5 px of pixel centres) to
    0.01 px of the 640 image (measured 0.0006 on the short demo, 0.0007 on the whole: the marker
    margin is grown on the reference grid, so only the coverage percentile's interpolation
    differs). The planner takes templates of the task's own camera, so the 640 task plans from
    the 640 template."""
    rig, original = replace(ZED, scale=2), short.template
    log = rig_log(rig)
    config = config_from_options(None, None, None, "auto")  # as ``ingest`` reads it
    (outcome,) = ingest_paths([log], tmp_path / "big.db", config)
    assert outcome.status == INGESTED
    with TemplateStore(tmp_path / "big.db") as store:
        template = store.get(outcome.id)  # the store's round trip is exact (test_ingest)
    assert template.scene.calibration.left.width == 640
    assert len(template.stamps) == len(original.stamps)
    assert deviation(template, original) <= 0.01
    for cam in CAMERAS:
        back = (template.paths[cam] - 0.5) / 2
        assert np.nanmax(np.abs(back - original.paths[cam])) <= 0.005
    task_log = rig_log(rig, task=True)
    done = run_plan(task_log, tmp_path / "big.db", out_path=tmp_path / "p.mcap")
    assert np.isfinite(done.plan.path_3d[:, -1]).all()


def test_a_fisheye_rig_gives_its_native_template(native, original, store, tmp_path):
    """A fisheye (equidistant) pair rendered natively by the sample world and rewritten with
    equidistant CameraInfo: the native log's template to 0.01 px (measured 7e-15), and that
    template as near the ground truth as the plumb_bob sample's (median px within 0.01;
    measured 0.074 and 0.069). The task rewritten the same way plans."""
    fisheye: Native = native(lens="equidistant")
    expected = fisheye.template
    template = ingest(build(tmp_path / "fisheye.mcap", fisheye.source, STEREO))
    assert template.scene.calibration.left.distortion_model == "equidistant"
    assert len(template.stamps) == len(expected.stamps)
    assert deviation(template, expected) <= 0.01
    sample = accuracy(original, SAMPLES / "exp1_subj01.mcap")
    assert accuracy(expected, fisheye.log).median_px <= sample.median_px + 0.01
    rest = native(lens="equidistant", task=True, seconds=0.5)  # 10 frames, as short_task
    task = build(tmp_path / "task.mcap", rest.source, STEREO)
    done = run_plan(task, store, out_path=tmp_path / "p.mcap")
    assert np.isfinite(done.plan.path_3d[:, -1]).all()


# -- calibration from files -------------------------------------------------------------------


def test_ros_calibration_yaml_per_camera_replaces_camera_info(short: Short, tmp_path):
    cals = calibrations(rig_records(short.source, STEREO))
    files = []
    for side in ("right", "left"):  # given in the wrong order: camera_name says which is which
        files.append(tmp_path / f"{side}.yaml")
        files[-1].write_text(ros_yaml(cals[side], f"stereo_{side}"))
    log = build(tmp_path / "nocaminfo.mcap", short.source, replace(STEREO, infos=NO_INFO))
    with pytest.raises(LogError, match=r"missing calibration: .* pass --calibration FILE"):
        ingest(log)
    template = ingest(log, calibration=files)
    assert deviation(template, short.template) <= 1e-9  # the YAML's decimal round trip


@pytest.mark.slow
@pytest.mark.parametrize("lens", ["plumb_bob", "equidistant"])
def test_kalibr_camchain_is_rectified_by_us(lens, short: Short, native, rig_log, tmp_path):
    """cam0/cam1 without CameraInfo; the camchain's rostopic names the pair; stereoRectify's P
    differs from the CameraInfo's (f 186 px radtan, 183 px fisheye, not 190), so paths are
    compared through both projections. The rectified thresholds follow P's focal length
    (``vision.units.rectified_scale``), so the pair is the source log's template mapped: to
    0.01 px (measured 3e-13 both; 0.0103 radtan when the smoothing bound ignored P)."""
    if lens == "plumb_bob":
        source, expected = short.source, short.template
    else:  # a fisheye pair, rendered natively (the whole demonstration: shared with the test above)
        fisheye = native(lens="equidistant")
        source, expected = fisheye.source, fisheye.template
    cals = calibrations(rig_records(source, STEREO))
    assert cals["left"].model == lens
    chain = tmp_path / "camchain.yaml"
    chain.write_text(
        kalibr_camchain(cals["left"], cals["right"], ["/cam0/image_raw", "/cam1/image_raw"], 0.068)
    )
    log = rig_log(KALIBR) if lens == "plumb_bob" else build(tmp_path / "k.mcap", source, KALIBR)
    template = ingest(log, calibration=[chain])
    assert template.scene.calibration.baseline == pytest.approx(0.068)
    assert deviation(template, expected) <= 0.01
    assert np.nanmax(np.linalg.norm(template.path_3d - expected.path_3d, axis=-1)) < 1e-6
    if lens == "plumb_bob":  # the user's way: ingest and plan with the same camchain
        own = tmp_path / "kalibr.db"
        done = tpi("ingest", "--store", own, "--calibration", chain, log)
        assert done.returncode == 0, done.stdout
        task_log = rig_log(KALIBR, task=True)
        done = tpi("plan", "--task", task_log, "--store", own, "--calibration", chain)
        assert done.returncode == 0, done.stderr


# -- refusals: one line naming the problem ----------------------------------------------------


def test_a_camchain_naming_topics_the_log_lacks_says_which_cameras_were_taken(
    short: Short, tmp_path
):
    """A camchain whose ``rostopic`` names are not in the log (one of another recording, or
    topics renamed since): the pair discovery finds is used, and the reading says so, naming
    the absent topics and the cameras taken, instead of a silent fallback."""
    cals = calibrations(rig_records(short.source, STEREO))
    chain = tmp_path / "camchain.yaml"
    absent = ["/cam0/image_raw", "/cam1/image_raw"]
    chain.write_text(kalibr_camchain(cals["left"], cals["right"], absent, 0.068))
    log = build(tmp_path / "named.mcap", short.source, replace(STEREO, infos=NO_INFO))
    config = config_from_options(None, None, None, "auto", calibration=[chain])
    notes = [n for n in read_log(log, config).warnings if "calibration file names" in n.text]
    assert len(notes) == 1
    taken = ["/stereo/left/image_raw", "/stereo/right/image_raw"]  # STEREO's names
    assert all(t in notes[0].text for t in absent + taken), notes[0].text
    config = config_from_options(None, taken[0], None, "auto", calibration=[chain])
    assert not [n for n in read_log(log, config).warnings if "calibration file" in n.text]


@pytest.mark.slow
def test_realsense_infrared_is_found_and_refused_as_grey(rig_log, tmp_path):
    """infra1/infra2 are a stereo pair, but grey: colour markers cannot be found in them."""
    log = rig_log(REALSENSE)
    message = (
        "/camera/infra1/image_rect_raw is mono8: colour markers need colour images "
        "(record a colour stream, or give the markers on a TrackedMarkers topic and pass "
        "--markers tracker)"
    )
    info = tpi("info", log)
    assert info.returncode == 1
    assert f"ingest would fail: {message}" in " ".join(info.stdout.split())
    done = tpi("ingest", "--store", tmp_path / "s.db", log)
    assert done.returncode == 1
    assert message in " ".join(done.stdout.split())


@pytest.mark.parametrize(
    ("factor", "problem"),
    [(0.0, "zero baseline: the right camera's P[0,3] is 0"), (-1.0, "wrong-signed baseline")],
)
def test_a_zero_or_wrong_signed_baseline_is_named(factor, problem, short: Short, tmp_path):
    log = build(tmp_path / "baseline.mcap", short.source, replace(ZED, baseline=factor))
    with pytest.raises(LogError, match=problem.replace("[", r"\[").replace("]", r"\]")):
        ingest(log)


@pytest.mark.slow
def test_two_rigs_are_ambiguous_and_the_same_flags_work_on_every_command(
    short: Short, short_task, store, tmp_path
):
    """Two ZED heads in one bag, calibrated by files: info, ingest, plan and view all refuse
    with the same line, and all take the same --left/--right/--calibration."""
    images = {
        side: tuple(
            Stream(f"/{head}/zed_node/{side}/image_rect_color", "bgra8")
            for head in ("front", "rear")
        )
        for side in CAMERAS
    }
    rig = Rig(images=images, infos=NO_INFO)
    cals = calibrations(rig_records(short.source, STEREO))
    files = []
    for side in CAMERAS:
        files.append(tmp_path / f"{side}.yaml")
        files[-1].write_text(ros_yaml(cals[side], side))
    demo_log = build(tmp_path / "two.mcap", short.source, rig)
    task_log = build(tmp_path / "two_task.mcap", short_task, rig)
    calibration = [a for f in files for a in ("--calibration", f)]
    flags = [
        "--left",
        "/rear/zed_node/left/image_rect_color",
        "--right",
        "/rear/zed_node/right/image_rect_color",
        *calibration,
    ]
    ambiguous = "2 stereo pairs fit equally"
    runs = {
        "info": ["info", demo_log, *calibration],
        "ingest": ["ingest", "--store", tmp_path / "a.db", demo_log, *calibration],
        "plan": ["plan", "--task", task_log, "--store", store, *calibration],
        "view": ["view", demo_log, "--save", tmp_path / "v.rrd", *calibration],
    }
    for name, args in runs.items():
        refused = tpi(*args)
        assert refused.returncode == 1, name
        assert ambiguous in " ".join((refused.stdout + refused.stderr).split()), name
    for name, args in runs.items():
        if name == "ingest":
            args = [*args[:3], *flags, demo_log]
        elif name == "plan":
            args = [*args[:5], *flags, "--out", tmp_path / "planned.mcap"]
        else:
            args = [*args[: -len(calibration)], *flags]
        done = tpi(*args)
        assert done.returncode == 0, (name, done.stdout, done.stderr)


@pytest.mark.slow
def test_view_refuses_an_ambiguous_log_like_ingest_and_takes_the_same_flags(short: Short, tmp_path):
    """Two ZED heads, each with its CameraInfo: view without flags refuses in the same one line
    as ingest (the candidates and the flags to pass), and shows only the chosen pair with them."""
    heads = ("front", "rear")
    images = {
        side: tuple(Stream(f"/{h}/zed_node/{side}/image_rect_color", "bgra8") for h in heads)
        for side in CAMERAS
    }
    infos = {side: tuple(f"/{h}/zed_node/{side}/camera_info" for h in heads) for side in CAMERAS}
    log = build(tmp_path / "two.mcap", short.source, Rig(images=images, infos=infos))
    refusals = {
        name: tpi(*args)
        for name, args in {
            "view": ["view", log, "--save", tmp_path / "v.rrd"],
            "ingest": ["ingest", "--store", tmp_path / "s.db", log],
        }.items()
    }
    lines = {}
    for name, done in refusals.items():
        assert done.returncode == 1, name
        (line,) = [x for x in (done.stdout + done.stderr).splitlines() if "fit equally" in x]
        lines[name] = line[line.index(str(log)) :]
    assert not (tmp_path / "v.rrd").exists()
    assert lines["view"] == lines["ingest"]
    assert "/front/zed_node/left/image_rect_color" in lines["view"]
    assert "/rear/zed_node/left/image_rect_color" in lines["view"]
    assert "--left /front/zed_node/left/image_rect_color --right" in lines["view"]
    rear = ["--left", "/rear/zed_node/left/image_rect_color"]
    done = tpi("view", log, "--save", tmp_path / "v.rrd", *rear)
    assert done.returncode == 0, done.stderr
    assert "(left 30 frames, right 30 frames)" in done.stdout  # one head's, not both (60)
    assert (tmp_path / "v.rrd").stat().st_size > 0
