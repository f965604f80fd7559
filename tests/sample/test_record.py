"""Logs of the sample world, read back by third-party readers: rosbags' AnyReader and mcap."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from tests.commands import tpi
from tpi_logs.logs.formats import LogFormat
from tpi_logs.sample.record import (
    GROUND_TRUTH_DECIMALS,
    log_name,
    sample_jobs,
    write_log,
    write_logs,
    write_sample_set,
)
from tpi_logs.sample.render import render
from tpi_logs.sample.world import make_demonstration
from tpi_logs.template import MARKERS

SAMPLE_LOGS = Path(__file__).resolve().parents[2] / "sample_logs"


def plain(value: Any) -> Any:
    """A decoded message as plain Python, whichever library decoded it.

    ROS 1 spellings are mapped to ROS 2: ``Header.seq`` dropped, ``CameraInfo.K`` read as ``k``.
    """
    if isinstance(value, np.ndarray | bytes | bytearray | memoryview):
        return np.asarray(bytearray(value) if not isinstance(value, np.ndarray) else value).tolist()
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    fields = getattr(value, "__dataclass_fields__", None) or getattr(value, "__slots__", None)
    if fields:
        return {
            k.lower(): plain(getattr(value, k)) for k in fields if k not in ("seq", "__msgtype__")
        }
    return value


def with_anyreader(path: Path) -> list[tuple[str, int, Any]]:
    """Every message via rosbags' AnyReader, with only the definitions the file carries."""
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        return [
            (c.topic, t, plain(reader.deserialize(raw, c.msgtype)))
            for c, t, raw in reader.messages()
        ]


def with_mcap(path: Path) -> list[tuple[str, int, Any]]:
    """Every message via the mcap library's ROS 2 decoder."""
    files = [path] if path.is_file() else sorted(path.glob("*.mcap"))
    assert files
    out = []
    for file in files:
        with file.open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, message, decoded in reader.iter_decoded_messages():
                out.append((channel.topic, message.log_time, plain(decoded)))
    return out


def canonical(messages: list[tuple[str, int, Any]]) -> list[tuple[str, int, Any]]:
    return sorted(messages, key=lambda m: (m[1], m[0]))


@pytest.fixture(scope="module")
def decoded(logs: dict[LogFormat, Path]) -> dict[str, list[tuple[str, int, Any]]]:
    return {
        "mcap": with_mcap(logs[LogFormat.MCAP]),
        "ros2-mcap/mcap": with_mcap(logs[LogFormat.ROS2_MCAP]),
        "ros2-mcap/rosbags": with_anyreader(logs[LogFormat.ROS2_MCAP]),
        "ros2/rosbags": with_anyreader(logs[LogFormat.ROS2]),
        "ros1/rosbags": with_anyreader(logs[LogFormat.ROS1]),
    }


def test_every_format_holds_the_same_messages(decoded, demo) -> None:
    reference = canonical(decoded["mcap"])
    assert len(reference) == 2 + demo.frames * 7  # info, waypoint; 2 x 3 per camera + 3-D
    for name, messages in decoded.items():
        assert canonical(messages) == reference, name


def test_topics_and_contents(decoded, demo) -> None:
    by_topic: dict[str, list[Any]] = {}
    for topic, _, message in canonical(decoded["mcap"]):
        by_topic.setdefault(topic, []).append(message)
    assert len(by_topic["/tpi/demo_info"]) == 1
    info = by_topic["/tpi/demo_info"][0]
    assert (info["kind"], info["experiment"], info["subject"]) == ("demonstration", 5, 7)
    assert len(by_topic["/tpi/ground_truth/waypoint"]) == 1
    for camera in ("left", "right"):
        images = by_topic[f"/stereo/{camera}/image_raw/compressed"]
        assert len(images) == demo.frames and images[0]["format"] == "jpeg"
        first = cv2.imdecode(np.array(images[0]["data"], np.uint8), cv2.IMREAD_COLOR)
        assert first.shape == (240, 320, 3)
        assert len(by_topic[f"/tpi/ground_truth/{camera}/markers"]) == demo.frames
    truth = by_topic["/tpi/ground_truth/markers"]
    assert truth[0]["names"] == list(MARKERS)
    xyz = np.array([[[p["x"], p["y"], p["z"]] for p in m["positions"]] for m in truth])
    # the world's markers exactly, rounded to the documented 1 µm (GROUND_TRUTH_DECIMALS)
    assert np.array_equal(xyz, np.round(demo.markers, GROUND_TRUTH_DECIMALS["m"]))
    assert not np.array_equal(xyz, demo.markers)


def test_camera_info_projects_ground_truth_3d_onto_ground_truth_2d(decoded) -> None:
    by_topic: dict[str, list[Any]] = {}
    for topic, _, message in canonical(decoded["ros1/rosbags"]):
        by_topic.setdefault(topic, []).append(message)
    xyz = np.array(
        [
            [[p["x"], p["y"], p["z"]] for p in m["positions"]]
            for m in by_topic["/tpi/ground_truth/markers"]
        ]
    ).reshape(-1, 3)
    for camera in ("left", "right"):
        info = by_topic[f"/stereo/{camera}/camera_info"][0]
        K, D = np.reshape(info["k"], (3, 3)), np.array(info["d"])
        R, P = np.reshape(info["r"], (3, 3)), np.reshape(info["p"], (3, 4))
        raw = np.array(
            [
                [[p["x"], p["y"]] for p in m["positions"]]
                for m in by_topic[f"/tpi/ground_truth/{camera}/markers"]
            ]
        ).reshape(-1, 2)
        baseline = -P[0, 3] / P[0, 0]
        projected, _ = cv2.projectPoints(xyz - [baseline, 0, 0], np.zeros(3), np.zeros(3), K, D)
        # both rounded (3-D to 1 µm ≈ 3e-4 px at 0.3 m, pixels to 1e-4 px): well under 1e-3 px
        assert np.abs(projected.reshape(-1, 2) - raw).max() < 1e-3
        assert np.array_equal(raw, np.round(raw, GROUND_TRUTH_DECIMALS["px"]), equal_nan=True)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
        rectified = cv2.undistortPoints(raw[:, None], K, D, R=R, P=P, criteria=crit).reshape(-1, 2)
        homogeneous = np.c_[xyz, np.ones(len(xyz))] @ P.T
        assert np.abs(rectified - homogeneous[:, :2] / homogeneous[:, 2:]).max() < 1e-3
    assert np.isclose(baseline, 0.068)


def digest(path: Path) -> str:
    files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


TASK_S = 0.5
"""Seconds of the task scenes written here: 10 frames, every one rendered, noised and encoded
as in a full log (the properties below hold frame by frame)."""


@pytest.fixture(scope="module")
def task_logs(tmp_path_factory: pytest.TempPathFactory) -> dict[LogFormat, Path]:
    """Task (2, 3) in every format, written together from one rendering (``write_logs``)."""
    folder = tmp_path_factory.mktemp("together")
    task = make_demonstration(2, 3).task(seconds=TASK_S)
    return write_logs({fmt: folder / log_name(2, 3, fmt, task=True) for fmt in LogFormat}, task)


@pytest.mark.parametrize("fmt", list(LogFormat))
def test_same_seed_identical_bytes(tmp_path: Path, fmt: LogFormat, task_logs) -> None:
    """The same seed is the same log, byte for byte: written alone (a new world and renderer)
    and written with the other formats from one rendering (``task_logs``)."""
    task = make_demonstration(2, 3).task(seconds=TASK_S)
    a = write_log(tmp_path / "a" / log_name(2, 3, fmt, task=True), task, fmt)
    assert a.name == task_logs[fmt].name
    assert digest(a) == digest(task_logs[fmt])
    if fmt is LogFormat.ROS1:  # and another seed is another log
        other = make_demonstration(2, 3, seed=1).task(seconds=TASK_S)
        assert digest(write_log(tmp_path / "c" / a.name, other, fmt)) != digest(a)


def test_committed_samples_regenerate_bit_for_bit(tmp_path: Path) -> None:
    """Three of the committed files, regenerated the way sample_logs/README.md says: a task and
    one demonstration in two formats (one rendering for both)."""
    names = {"task_exp3_subj02.mcap", "exp1_subj01.bag", "exp1_subj01_ros2"}
    jobs = sample_jobs(range(1, 6), 2, "mcap", 0, tasks=True, also=["ros1", "ros2"])
    chosen = [j for j in jobs if log_name(j.experiment, j.subject, j.fmt, task=j.task) in names]
    assert len(chosen) == 3
    written = write_sample_set(tmp_path, chosen, workers=1)
    assert [w.path.name for w in written] == [
        log_name(j.experiment, j.subject, j.fmt, task=j.task) for j in chosen
    ]
    for log in written:
        assert digest(log.path) == digest(SAMPLE_LOGS / log.path.name)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--format", "mp4"], "--format"),
        (["--subjects", "0"], "--subjects 0"),
        (["--experiments", "0-2"], "--experiments"),
    ],
)
def test_bad_input_one_line_error_and_nothing_written(tmp_path, args, message) -> None:
    out = tmp_path / "out"
    result = tpi("sample", str(out), "--subjects", "1", *args)
    assert result.returncode == 1
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error:")
    assert message in result.stderr
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.slow
def test_unwritable_directory(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = tpi("sample", str(blocker / "out"), "--subjects", "1", "--experiments", "1")
    assert result.returncode == 1 and result.stderr.count("\n") == 1
    assert str(blocker / "out") in result.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


@pytest.mark.slow
def test_command_writes_demonstrations_and_tasks(tmp_path: Path) -> None:
    result = tpi("sample", str(tmp_path), "--experiments", "4", "--subjects", "1", "--tasks")
    assert result.returncode == 0, result.stderr
    assert "wrote 2 logs" in result.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "exp4_subj01.mcap",
        "task_exp4_subj01.mcap",
    ]
    task = with_mcap(tmp_path / "task_exp4_subj01.mcap")
    assert task[0][2]["kind"] == "task"
    assert sum(topic == "/stereo/left/image_raw/compressed" for topic, _, _ in task) == 20


def test_raw_images_are_the_rendered_frames(tmp_path: Path) -> None:
    task = make_demonstration(3, 5).task(seconds=TASK_S)
    path = write_log(tmp_path / "raw.mcap", task, "mcap", compressed=False)
    frames = [m for t, _, m in canonical(with_mcap(path)) if t == "/stereo/right/image_raw"]
    assert len(frames) == 10 and frames[0]["encoding"] == "rgb8"
    image = np.array(frames[3]["data"], np.uint8).reshape(240, 320, 3)
    assert np.array_equal(image, render(task, 3, "right")[0])
