"""Real logs (written by the project's LogWriter) replayed into .rrd files and read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.viewer.viewer_samples import STEP, T0, read_rrd, write_plan_log, write_scene_log
from tpi_logs.errors import LogError
from tpi_logs.template import MARKERS
from tpi_logs.viewer import blueprint, save_rrd
from tpi_logs.viewer.frames import FrameClock
from tpi_logs.viewer.scene import log_scene_log


def replay(log: Path, out: Path):  # type: ignore[no-untyped-def]
    summaries = []

    def build(rec):  # type: ignore[no-untyped-def]
        summaries.append(log_scene_log(rec, log))
        return blueprint(cameras=sorted(summaries[0].frames), facts=summaries[0].facts)

    save_rrd(out, build)
    return summaries[0], read_rrd(out)


NAMES = {"mcap": "s.mcap", "ros1": "s.bag", "ros2": "s_bag"}


@pytest.mark.parametrize(("fmt", "compressed"), [("mcap", False), ("ros1", True), ("ros2", True)])
def test_cameras_markers_and_ground_truth(tmp_path: Path, fmt: str, compressed: bool) -> None:
    log = write_scene_log(tmp_path / NAMES[fmt], fmt, frames=6, compressed=compressed)
    summary, rec = replay(log, tmp_path / "s.rrd")
    assert summary.frames == {"left": 6, "right": 6}
    image = "Image:buffer" if not compressed else "EncodedImage:blob"
    for cam in ("left", "right"):
        entity = rec.entities[f"/world/rig/{cam}/image"]
        assert image in entity.components
        assert rec.frames(f"/world/rig/{cam}/image") == list(range(6))
        assert rec.frames(f"/world/rig/{cam}/image", "stamp") == [T0 + i * STEP for i in range(6)]
        assert rec.entities[f"/world/rig/{cam}"].static
        for name in MARKERS:
            assert f"/world/rig/{cam}/ground_truth/markers/{name}" in rec.entities
    # ground truth 3-D sits on the same frames as the images; tracks grow from the second frame
    assert rec.frames("/world/ground_truth/markers/hand") == list(range(6))
    assert rec.frames("/world/ground_truth/tracks/hand") == list(range(1, 6))
    assert "/world/waypoints" in rec.entities and "/world/obstacles" in rec.entities
    assert summary.skipped == {}
    assert {("2D", "world/rig/left"), ("2D", "world/rig/right"), ("3D", "world")} <= rec.views


def test_tracker_markers_are_triangulated_and_shown_in_raw_pixels(tmp_path: Path) -> None:
    from tests.factories import distorted_pair
    from tpi_logs.vision.undistort import distort_points

    log = write_scene_log(tmp_path / "s.mcap", frames=4, tracker=True)
    _, rec = replay(log, tmp_path / "s.rrd")
    stereo = distorted_pair()
    for frame in range(4):
        truth = _by_frame(rec, "/world/ground_truth/markers/hand")[frame]
        np.testing.assert_allclose(_by_frame(rec, "/world/markers/hand")[frame], truth, atol=1e-6)
        X = np.append(truth, 1.0) @ stereo.left.P.T
        raw = distort_points(X[:2] / X[2], stereo.left)
        shown = _by_frame(rec, "/world/rig/left/markers/hand")[frame]
        np.testing.assert_allclose(shown, raw, atol=1e-3)  # rerun stores float32


def test_unsupported_image_encoding_is_skipped_and_reported(tmp_path: Path) -> None:
    from tpi_logs.logs.schemas import typestore
    from tpi_logs.logs.write import LogWriter

    T = typestore().types
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="depth"
    )
    depth = T["sensor_msgs/msg/Image"](
        header=header,
        height=2,
        width=2,
        encoding="16UC1",
        is_bigendian=0,
        step=4,
        data=np.zeros(8, np.uint8),
    )
    with LogWriter(tmp_path / "d.mcap", "mcap") as writer:
        writer.write("/depth/image_raw", "sensor_msgs/msg/Image", depth, 10**9)
    summary, rec = replay(tmp_path / "d.mcap", tmp_path / "d.rrd")
    assert summary.skipped == {"/depth/image_raw": "image encoding '16UC1' not shown"}
    assert summary.frames == {}
    assert not any(entity.endswith("/image") for entity in rec.entities)


def test_log_without_cameras_shows_the_rest_and_says_so(tmp_path: Path) -> None:
    log = write_scene_log(tmp_path / "s.mcap", frames=4, cameras=False)
    summary, rec = replay(log, tmp_path / "s.rrd")
    assert summary.frames == {}
    assert "cameras" in summary.skipped and "no image topics" in summary.describe()
    assert rec.frames("/world/ground_truth/markers/hand") == list(range(4))
    assert not any(e.endswith("/image") for e in rec.entities)


def test_not_a_log_is_a_log_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not a log at all")
    with pytest.raises(LogError, match=r"bad\.mcap"):
        save_rrd(tmp_path / "x.rrd", lambda rec: (log_scene_log(rec, bad), blueprint())[1])
    assert not (tmp_path / "x.rrd").exists()


def test_frame_clock_groups_jittered_stamps_and_early_messages() -> None:
    clock = FrameClock(tolerance_ns=5)
    assert clock.frame(100, opens=False) == 0  # marker before the first image
    assert clock.frame(101, opens=True) == 0
    assert clock.frame(103, opens=True) == 0  # right camera, 2 ns jitter
    assert clock.frame(150, opens=False) == 1  # marker of the next frame, image not yet here
    assert clock.frame(151, opens=True) == 1
    assert clock.frame(104, opens=False) == 0  # late message of frame 0
    # planned steps past the last image continue at the frame rate (50 ns here)
    assert [clock.frame(s, opens=False) for s in (201, 251, 402)] == [2, 3, 6]


def test_sample_world_task_log(tmp_path: Path) -> None:
    from tpi_logs.sample.record import write_log
    from tpi_logs.sample.world import make_demonstration

    demo = make_demonstration(5, 1).task(seconds=0.5)
    log = write_log(tmp_path / "task.mcap", demo, "mcap", task=False, compressed=True)
    summary, rec = replay(log, tmp_path / "task.rrd")
    n = demo.frames
    assert summary.frames == {"left": n, "right": n}
    # the right camera's stamps jitter by < 1 ms: both cameras share the frame index
    assert rec.frames("/world/rig/left/image") == list(range(n))
    assert rec.frames("/world/rig/right/image") == list(range(n))
    assert rec.frames("/world/rig/right/image", "stamp") == demo.stamps_right.tolist()
    assert rec.frames("/world/ground_truth/markers/hand") == list(range(n))
    assert "/world/ground_truth/waypoints" in rec.entities  # experiment 5's true waypoint
    # markers found in the pixels agree with the ground-truth projections, and so does 3-D
    for name in MARKERS:
        for root in ("/world/rig/left", "/world/rig/right", "/world"):
            found = _by_frame(rec, f"{root}/markers/{name}")
            truth = _by_frame(rec, f"{root}/ground_truth/markers/{name}")
            common = sorted(set(found) & set(truth))
            assert len(common) >= n // 2, (root, name)
            error = np.array([np.linalg.norm(found[f] - truth[f]) for f in common])
            # measured: 2-D ≤ 0.41 px; 3-D median ≤ 5.2 mm, max 14 mm (depth from a 68 mm baseline)
            if root == "/world":
                assert np.median(error) < 0.008 and error.max() < 0.02, (name, error)
            else:
                assert error.max() < 0.5, (root, name, error)


def _by_frame(rec, entity: str) -> dict[int, np.ndarray]:  # type: ignore[no-untyped-def]
    """Frame → the point logged at that frame (Points2D or Points3D)."""
    e = rec.entities[entity]
    column = next(c for c in e.values if c.endswith(":positions"))
    frames = e.times["frame"]
    rows = e.values[column]
    return {f: np.array(r[0]) for f, r in zip(frames, rows, strict=True) if r}


def test_plan_channels_of_an_output_log(tmp_path: Path) -> None:
    log = write_plan_log(tmp_path / "out.mcap", steps=4)
    summary, rec = replay(log, tmp_path / "out.rrd")
    assert summary.skipped == {
        "cameras": "no image topics in the log",
        "left calibration": "control pairs drawn undistorted",  # the log has no CameraInfo
    }
    # overlays in the left camera's image space, one row per planned step
    points = rec.entities["/world/rig/left/plan/annotations/points"]
    assert [len(row) for row in points.values["Points2D:positions"]] == [2, 3, 4, 5]
    assert rec.frames("/world/rig/left/plan/annotations/lines") == [0, 1, 2, 3]
    labels = rec.entities["/world/rig/left/plan/annotations/labels"].values["Points2D:labels"]
    assert labels == [[f"step {i}"] for i in range(4)]
    assert rec.frames("/world/plan/pose", "stamp") == [T0 + i * STEP for i in range(4)]
    strip = rec.entities["/world/plan/path"].values["LineStrips3D:strips"][0][0]
    assert len(strip) == 4
    # the chosen plan's facts and an alternative's do not collide: tables, not flat series
    assert summary.facts == ["facts/plan", "facts/alternatives/2"]
    main = rec.entities["/facts/plan"].values["TextDocument:text"][0][0]
    alternative = rec.entities["/facts/alternatives/2"].values["TextDocument:text"][0][0]
    assert "| bending_energy | 0.50 |" in main and "| bending_energy | 0.90 |" in alternative
    assert main.startswith("# plan") and alternative.startswith("# alternative 2")
    assert "| IPA iterations |" in main
    assert not any(e.startswith("/metrics") for e in rec.entities)
    # control pairs are drawn with the plan on the camera's frames: no near-empty plan panel
    assert "/world/rig/left/plan/control_pairs" in rec.entities
    assert summary.spaces == set()
