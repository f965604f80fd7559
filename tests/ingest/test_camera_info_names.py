"""CameraInfo topics named beside the images, not under them: ``/camera_info_left``.

Some drivers name a stereo pair's topics ``/image_left``, ``/image_right``,
``/camera_info_left``, ``/camera_info_right``: no camera namespace to share. The pair was found
and then refused as "missing calibration: no CameraInfo for the left camera" though both were
there. The log is the sample demonstration (its first 30 frames, ``short``) under those names
(mcap's writer).
"""

from __future__ import annotations

from pathlib import Path

from tests.foreign import Rig, Stream, build
from tests.ingest.conftest import Short, deviation
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.ingest.discover import discover
from tpi_logs.logs.read import TopicInfo

BESIDE = Rig(
    images={"left": (Stream("/image_left", "rgb8"),), "right": (Stream("/image_right", "rgb8"),)},
    infos={"left": "/camera_info_left", "right": "/camera_info_right"},
)


def test_camera_info_named_beside_the_images_gives_the_sample_template(short: Short, tmp_path):
    demo, original = short.source, short.template
    log = build(tmp_path / "beside.mcap", demo, BESIDE)
    template = template_of(read_log(log))[0]
    assert deviation(template, original) < 1e-9


def test_another_rigs_camera_info_is_never_taken() -> None:
    image, info = "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo"
    names = {
        "/front/left/image": image,
        "/front/right/image": image,
        "/rear/left/camera_info": info,
        "/rear/right/camera_info": info,
    }
    streams = discover(Path("x.mcap"), {n: TopicInfo(n, t, 10) for n, t in names.items()})
    assert [streams.cameras[s].info for s in ("left", "right")] == [None, None]
