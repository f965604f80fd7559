"""A stereo_image_proc record-all log: raw and rectified frames beside one CameraInfo per camera.

ROS's image_proc publishes ``image_rect_color`` (frames it rectified with the camera's
CameraInfo) in the camera's namespace, beside the driver's ``image_raw`` and the one
``camera_info``, which by ROS's convention calibrates ``image_raw``. Discovery prefers
rectified topics (a ZED's ``left/image_rect_color`` has a CameraInfo of its own), so it read the
rectified frames and undistorted and rectified their markers a second time with the raw
camera's calibration: a template 11.5 px off the raw frames', with detections dropped as off
the epipolar line. The log is written by mcap's own writer: the sample demonstration's raw
frames and their rectification by OpenCV with the sample's CameraInfo.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.commands import tpi
from tests.foreign import CAMERA_INFO, COMPRESSED, IMAGE, SIDES, Record, Source, write_log
from tests.foreign import _decoded as decoded
from tests.ingest.conftest import Short, deviation
from tpi_logs.ingest.build import read_log, template_of


def rectified(source: Source) -> list[Record]:
    """``source`` with each camera's frames also rectified (``cv2.remap``) on ``image_rect_color``
    in the camera's namespace, as image_proc publishes them."""
    infos = {s: next(r.msg for r in source.records if r.topic == f"/stereo/{s}/camera_info")
             for s in SIDES}  # fmt: skip
    maps = {}
    for side, m in infos.items():
        K, P = np.array(m.k).reshape(3, 3), np.array(m.p).reshape(3, 4)
        R, D = np.array(m.r).reshape(3, 3), np.array(m.d)
        maps[side] = cv2.initUndistortRectifyMap(K, D, R, P[:, :3], (m.width, m.height), 5)
    out = []
    for r in source.records:
        side = next((s for s in SIDES if r.topic == f"/stereo/{s}/image_raw/compressed"), None)
        out.append(r)
        if side is not None and r.msgtype == COMPRESSED:
            rect = cv2.remap(np.ascontiguousarray(decoded(bytes(r.msg.data))), *maps[side], 1)
            h, w = rect.shape[:2]
            msg = source.store.types[IMAGE](
                copy.copy(r.msg.header), h, w, "rgb8", 0, w * 3, rect.reshape(-1)
            )
            out.append(Record(f"/stereo/{side}/image_rect_color", IMAGE, r.log_ns, msg))
    assert sum(r.msgtype == CAMERA_INFO for r in out) > 0
    return out


@pytest.fixture(scope="module")
def record_all(short: Short, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("image_proc") / "stereo_image_proc.mcap"
    return write_log(path, rectified(short.source), "mcap", short.source.store)


def test_the_raw_frames_the_camera_info_calibrates_are_read(record_all: Path) -> None:
    ran = tpi("info", "--json", record_all)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    uses = {t["topic"]: t["use"] for t in json.loads(ran.stdout)["topics"]}
    assert uses["/stereo/left/image_raw/compressed"].startswith("left images")
    assert uses["/stereo/right/image_raw/compressed"].startswith("right images")
    assert uses["/stereo/left/image_rect_color"] == "not used"


def test_its_template_is_the_raw_frames_template(record_all: Path, short: Short) -> None:
    template, _ = template_of(read_log(record_all))
    assert deviation(template, short.template) < 1e-9


def test_rectified_frames_alone_with_the_raw_camera_info_draw_a_warning(
    short: Short, tmp_path: Path
) -> None:
    """Only image_proc's output recorded: nothing says the frames were rectified but the name,
    and their CameraInfo (with the lens's distortion) calibrates raw frames. The template is
    made as from raw frames (off by the lens's distortion), so ingest says so."""
    records = [r for r in rectified(short.source) if "image_raw" not in r.topic]
    log = write_log(tmp_path / "rect_only.mcap", records, "mcap", short.source.store)
    ran = tpi("ingest", "--json", log, "--store", tmp_path / "s.sqlite")
    assert ran.returncode == 0, ran.stdout + ran.stderr
    (row,) = json.loads(ran.stdout)
    said = [w for w in row["warnings"] if "named rectified" in w]
    assert said == [
        "/stereo/left/image_rect_color and /stereo/right/image_rect_color are named rectified, "
        "but their CameraInfo has lens distortion: it calibrates raw frames, so the markers are "
        "undistorted as if these were raw; record the raw frames (image_raw) beside them"
    ]
