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


def test_a_whole_pair_is_preferred_and_image_over_compressed() -> None:
    log = {
        "/cam_left/image_raw": IMAGE,
        "/cam_left/image_raw/compressed": COMPRESSED,
        "/cam_right/image_raw/compressed": COMPRESSED,
        "/cam_left/camera_info": CAMERA_INFO,
        "/cam_right/camera_info": CAMERA_INFO,
    }
    found = discover(LOG, topics(**log))
    # the two compressed topics are one stream of both cameras; the lone raw left is not
    assert found.cameras["left"].image == "/cam_left/image_raw/compressed"
    assert found.cameras["right"].info == "/cam_right/camera_info"
    found = discover(LOG, topics(**log, **{"/cam_right/image_raw": IMAGE}))
    assert found.cameras["right"].image == "/cam_right/image_raw"
    assert found.cameras["left"].image == "/cam_left/image_raw"


def _zed_side(side: str) -> dict[str, str]:
    ns = f"/zed2/zed_node/{side}"
    return {
        f"{ns}/image_rect_color": IMAGE,
        f"{ns}/image_rect_gray": IMAGE,
        f"{ns}_raw/image_raw_color": IMAGE,
        f"{ns}_raw/image_raw_gray": IMAGE,
        f"{ns}/image_rect_color/compressed": COMPRESSED,
        f"{ns}/camera_info": CAMERA_INFO,
        f"{ns}_raw/camera_info": CAMERA_INFO,
    }


def test_a_zed_record_all_bag_resolves_to_rectified_colour() -> None:
    log = topics(
        **_zed_side("left"),
        **_zed_side("right"),
        **{"/zed2/zed_node/depth/depth_registered": IMAGE},
    )
    found = discover(LOG, log)
    assert found.cameras["left"].image == "/zed2/zed_node/left/image_rect_color"
    assert found.cameras["right"].image == "/zed2/zed_node/right/image_rect_color"
    assert found.cameras["right"].info == "/zed2/zed_node/right/camera_info"
    raw = discover(LOG, log, Overrides(left="/zed2/zed_node/left_raw/image_raw_color"))
    assert raw.cameras["right"].image == "/zed2/zed_node/right_raw/image_raw_color"
    assert raw.cameras["left"].info == "/zed2/zed_node/left_raw/camera_info"


@pytest.mark.parametrize(
    ("left", "right", "infos"),
    [
        ("/cam0/image_raw", "/cam1/image_raw", ("/cam0/camera_info", "/cam1/camera_info")),
        (
            "/camera/infra1/image_rect_raw",
            "/camera/infra2/image_rect_raw",
            ("/camera/infra1/camera_info", "/camera/infra2/camera_info"),
        ),
    ],
)
def test_numbered_cameras_pair_up_lower_number_left(left, right, infos) -> None:
    log = topics(**{left: IMAGE, right: IMAGE, infos[0]: CAMERA_INFO, infos[1]: CAMERA_INFO})
    found = discover(LOG, log)
    assert (found.cameras["left"].image, found.cameras["right"].image) == (left, right)
    assert (found.cameras["left"].info, found.cameras["right"].info) == infos


def test_grey_pairs_come_after_colour_and_a_probe_tells_them_apart() -> None:
    log = topics(
        **{
            "/a/left/image": IMAGE,
            "/a/right/image": IMAGE,
            "/b/left/image": IMAGE,
            "/b/right/image": IMAGE,
            "/a/left/camera_info": CAMERA_INFO,
            "/a/right/camera_info": CAMERA_INFO,
            "/b/left/camera_info": CAMERA_INFO,
            "/b/right/camera_info": CAMERA_INFO,
        }
    )
    with pytest.raises(LogError, match=r"2 stereo pairs fit equally .*--left /a/left/image"):
        discover(LOG, log)
    found = discover(LOG, log, probe=lambda t: "mono8" if t.startswith("/a") else "bgra8")
    assert found.cameras["left"].image == "/b/left/image"
    grey = discover(LOG, log, Overrides(left="/a/left/image"), probe=lambda t: "mono8")
    with pytest.raises(LogError, match="is mono8: colour markers need colour images"):
        require_stereo(LOG, grey, log)


def test_image_topics_that_make_no_pair_are_named() -> None:
    log = topics(**{"/front/image": IMAGE, "/back/image": IMAGE})
    with pytest.raises(
        LogError,
        match=r"no stereo cameras found among the image topics "
        r"\(/back/image, /front/image\): name the pair with --left",
    ):
        require_stereo(LOG, discover(LOG, log), log)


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
