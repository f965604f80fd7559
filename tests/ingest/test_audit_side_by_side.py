"""A ZED's side-by-side stereo topic, and --left/--right naming one topic, are refused plainly.

The ZED wrapper also publishes ``.../stereo/image_rect_color``, both cameras in one frame; a
bag of only that topic (written here by rosbags' ROS 2 writer, the sample's left and right
frames side by side, bgra8) was refused with advice that cannot work (name the pair with
--left/--right: there is one topic), and ``--left T --right T`` with a missing calibration or
"no stereo frame pairs". Both now say what is wrong and what to record, in one line.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from tests.commands import tpi, tpi_process
from tests.foreign import (
    COMPRESSED,
    IMAGE,
    ZED,
    Record,
    Source,
    _decoded,
    _image_msg,
    build,
    write_log,
)

SBS = "/zed2i/zed_node/stereo/image_rect_color"


def side_by_side(source: Source, pairs: int = 6) -> list[Record]:
    """The first ``pairs`` stereo frames of ``source`` as one side-by-side bgra8 topic."""
    frames: dict[str, list[Record]] = {"left": [], "right": []}
    for r in source.records:
        if r.msgtype == COMPRESSED:
            frames["left" if "/left/" in r.topic else "right"].append(r)
    out = []
    for left, right in list(zip(frames["left"], frames["right"], strict=False))[:pairs]:
        both = np.hstack([_decoded(bytes(left.msg.data)), _decoded(bytes(right.msg.data))])
        header = copy.copy(left.msg.header)
        header.frame_id = "zed2i_left_camera_frame"
        out.append(Record(SBS, IMAGE, left.log_ns, _image_msg(source.store, header, both, "bgra8")))
    return out


@pytest.fixture(scope="module")
def sbs_bag(demo: Source, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("sbs")
    return write_log(folder / "zed_sbs_ros2", side_by_side(demo), "ros2", demo.store)


def test_a_side_by_side_only_bag_is_refused_saying_so(sbs_bag: Path, tmp_path: Path) -> None:
    ran = tpi_process("ingest", sbs_bag, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 1
    assert "Traceback" not in ran.stderr
    (line,) = [t for t in ran.stdout.splitlines() if t.startswith("failed:")]
    assert f"one image topic, {SBS}; it looks like a side-by-side image" in line
    assert ".../left/image_rect_color and .../right/image_rect_color" in line
    assert "--left TOPIC --right TOPIC" not in line


def test_info_predicts_the_same_refusal(sbs_bag: Path) -> None:
    ran = tpi("info", sbs_bag)
    assert ran.returncode == 1
    assert "it looks like a side-by-side image" in ran.stdout.strip().splitlines()[-1]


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
