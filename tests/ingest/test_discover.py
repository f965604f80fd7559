"""Topic discovery by type and name, overrides, and the one-line reasons for unusable logs."""

from __future__ import annotations

from pathlib import Path

import pytest

from tpi_logs.errors import LogError
from tpi_logs.ingest.discover import (
    CAMERA_INFO,
    COMPRESSED,
    IMAGE,
    TRACKED,
    Overrides,
    discover,
    require_stereo,
)
from tpi_logs.logs.read import TopicInfo as Topic

LOG = Path("demo.mcap")


def topics(**named: str) -> dict[str, Topic]:
    return {name: Topic(name, t, 10) for name, t in named.items()}


CONTRACT = {
    "/stereo/left/image_raw": IMAGE,
    "/stereo/right/image_raw": IMAGE,
    "/stereo/left/camera_info": CAMERA_INFO,
    "/stereo/right/camera_info": CAMERA_INFO,
    "/tpi/demo_info": "tpi_msgs/msg/DemoInfo",
    "/tpi/ground_truth/left/markers": TRACKED,
    "/tpi/ground_truth/right/markers": TRACKED,
}


def test_the_contract_topics_are_found_and_ground_truth_is_never_used() -> None:
    found = discover(LOG, {n: Topic(n, t, 5) for n, t in CONTRACT.items()})
    assert found.cameras["left"].image == "/stereo/left/image_raw"
    assert found.cameras["right"].info == "/stereo/right/camera_info"
    assert found.cameras["left"].markers is None
    assert found.marker_source == "images"
    assert found.demo_info == "/tpi/demo_info"
    assert not any("ground_truth" in t for t in found.topics())
    require_stereo(LOG, found, {})


def test_raw_images_are_preferred_to_compressed_and_foreign_names_work() -> None:
    found = discover(
        LOG,
        topics(
            **{
                "/cam_left/image_raw": IMAGE,
                "/cam_left/image_raw/compressed": COMPRESSED,
                "/cam_right/image_raw/compressed": COMPRESSED,
                "/cam_left/camera_info": CAMERA_INFO,
                "/cam_right/camera_info": CAMERA_INFO,
            }
        ),
    )
    assert found.cameras["left"].image == "/cam_left/image_raw"
    assert found.cameras["right"].image == "/cam_right/image_raw/compressed"
    assert found.cameras["right"].info == "/cam_right/camera_info"


def test_overrides_replace_discovery_and_are_checked() -> None:
    log = topics(
        **{"/a/img": IMAGE, "/b/img": IMAGE, "/a/info": CAMERA_INFO, "/b/info": CAMERA_INFO}
    )
    found = discover(LOG, log, Overrides(left="/a/img", right="/b/img"))
    assert found.cameras["left"].info == "/a/info" and found.cameras["right"].info == "/b/info"
    with pytest.raises(LogError, match=r"/c/img \(from --left\) is not in the log"):
        discover(LOG, log, Overrides(left="/c/img"))
    with pytest.raises(LogError, match="expected sensor_msgs/msg/Image"):
        discover(LOG, log, Overrides(left="/a/info"))


def test_a_tracker_only_log_uses_the_tracker() -> None:
    found = discover(
        LOG,
        topics(
            **{
                "/mocap/left/markers": TRACKED,
                "/mocap/right/markers": TRACKED,
                "/mocap/left/camera_info": CAMERA_INFO,
                "/mocap/right/camera_info": CAMERA_INFO,
            }
        ),
    )
    assert found.marker_source == "tracker"
    assert found.cameras["right"].markers == "/mocap/right/markers"
    require_stereo(LOG, found, {})


@pytest.mark.parametrize(
    ("drop", "retype", "reason"),
    [
        (("/stereo/right/image_raw",), {}, r"no stereo pair: only the left camera"),
        (("/stereo/left/camera_info",), {}, "missing calibration: no CameraInfo for the left"),
        ((), {"/stereo/left/image_raw": "std_msgs/msg/String"}, "image_raw is std_msgs/msg/String"),
    ],
)
def test_unusable_logs_name_the_reason(drop: tuple[str, ...], retype: dict, reason: str) -> None:
    log = {n: Topic(n, retype.get(n, t), 5) for n, t in CONTRACT.items() if n not in drop}
    if retype:
        log = {n: Topic(n, retype.get(n, t.msgtype), 5) for n, t in log.items()}
        log.pop("/stereo/right/image_raw")
        reason = "no stereo cameras found.*" + reason
    with pytest.raises(LogError, match=reason):
        require_stereo(LOG, discover(LOG, log), log)
