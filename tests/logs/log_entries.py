"""A handful of real messages of every type of the log contract, for the reader/writer tests."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from tpi_logs.logs.schemas import typestore

T0 = 1_700_000_000_000_000_000
"""First stamp, ns (a realistic wall-clock epoch)."""
STEP = 50_000_000
"""20 Hz."""


@dataclass(frozen=True)
class Entry:
    """One message to write: topic, type, typestore object, log time."""

    topic: str
    msgtype: str
    message: object
    stamp_ns: int


def contract_messages() -> list[Entry]:
    T = typestore().types
    rng = np.random.default_rng(7)

    def header(i: int, frame: str) -> object:
        ns = T0 + i * STEP
        stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def point(x: float, y: float, z: float = 0.0) -> object:
        return T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z))

    color = T["foxglove_msgs/msg/Color"]
    point2 = T["foxglove_msgs/msg/Point2"]
    out: list[Entry] = []

    def add(i: int, topic: str, msgtype: str, **fields: object) -> None:
        out.append(Entry(topic, msgtype, T[msgtype](**fields), T0 + i * STEP))

    add(
        0,
        "/tpi/demo_info",
        "tpi_msgs/msg/DemoInfo",
        header=header(0, ""),
        kind="demonstration",
        experiment=3,
        subject=2,
        trial=4,
        seed=12345,
        scene="table",
        generator="tests",
    )
    add(
        0,
        "/tpi/waypoints",
        "tpi_msgs/msg/Waypoints",
        header=header(0, "stereo_left_optical"),
        points=[point(0.1, 0.2, 0.9)],
        tolerances=np.array([0.01]),
        obstacle_centres=[point(0.0, 0.1, 1.0), point(-0.1, 0.0, 1.1)],
        obstacle_radii=np.array([0.05, 0.02]),
    )
    for i in range(3):
        for cam in ("left", "right"):
            frame = f"stereo_{cam}_optical"
            pixels = rng.integers(0, 255, (24, 32, 3), dtype=np.uint8)
            add(
                i,
                f"/stereo/{cam}/image_raw",
                "sensor_msgs/msg/Image",
                header=header(i, frame),
                height=24,
                width=32,
                encoding="rgb8",
                is_bigendian=0,
                step=96,
                data=pixels.reshape(-1),
            )
            add(
                i,
                f"/stereo/{cam}/image_raw/compressed",
                "sensor_msgs/msg/CompressedImage",
                header=header(i, frame),
                format="jpeg",
                data=rng.integers(0, 255, 100, dtype=np.uint8),
            )
            roi = T["sensor_msgs/msg/RegionOfInterest"](
                x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
            )
            add(
                i,
                f"/stereo/{cam}/camera_info",
                "sensor_msgs/msg/CameraInfo",
                header=header(i, frame),
                height=240,
                width=320,
                distortion_model="plumb_bob",
                d=np.array([-0.1, 0.01, 0.0, 0.0, 0.0]),
                k=np.array([300.0, 0, 160, 0, 300, 120, 0, 0, 1]),
                r=np.eye(3).reshape(-1),
                p=np.array(
                    [300.0, 0, 160, -18.0 if cam == "right" else 0.0, 0, 300, 120, 0, 0, 0, 1, 0]
                ),
                binning_x=0,
                binning_y=0,
                roi=roi,
            )
            add(
                i,
                f"/tpi/ground_truth/{cam}/markers",
                "tpi_msgs/msg/TrackedMarkers",
                header=header(i, frame),
                names=["shoulder", "elbow", "wrist", "hand"],
                positions=[point(*rng.uniform(0, 300, 2)) for _ in range(4)],
                visible=np.array([True, True, False, True]),
                rectified=False,
            )
        add(
            i,
            "/tpi/ground_truth/markers",
            "tpi_msgs/msg/TrackedMarkers",
            header=header(i, "stereo_left_optical"),
            names=["hand"],
            positions=[point(*rng.uniform(-1, 1, 3))],
            visible=np.array([True]),
            rectified=True,
        )
    add(
        1,
        "/tpi/features/left",
        "tpi_msgs/msg/SceneFeatures",
        header=header(1, "stereo_left_optical"),
        positions=[point(10, 20), point(30.5, 40.25)],
        rectified=True,
        sizes=np.array([3.0, 4.5], np.float32),
        angles=np.array([10.0, 200.0], np.float32),
        roles=np.array([0, 3], np.uint8),
        descriptor_type="sift",
        descriptor_length=128,
        descriptors=rng.uniform(0, 1, 256).astype(np.float32),
    )
    add(
        1,
        "/tpi/plan/control_pairs",
        "tpi_msgs/msg/ControlPairs",
        header=header(1, "stereo_left_optical"),
        camera="left",
        template_points=[point(1, 2), point(3, 4)],
        task_points=[point(1.5, 2.5), point(3, 5)],
        roles=np.array([0, 1], np.uint8),
    )
    add(
        2,
        "/tpi/plan/info",
        "tpi_msgs/msg/PlanInfo",
        header=header(2, ""),
        template_id="abc123",
        generator="tests",
        space="image",
        lam=0.1,
        radius=5.0,
        grid=7,
        route="dijkstra",
        evidence="features",
        confidence=0.9,
        k=3,
        ipa_iterations=4,
        converged=True,
        warnings=["a warning"],
        metric_names=["apd_px", "r2"],
        metric_values=np.array([1.5, 0.97]),
        parameters_json='{"lam": 0.1}',
    )
    ts = T["builtin_interfaces/msg/Time"](sec=1, nanosec=2)
    add(
        2,
        "/tpi/plan/left/overlay",
        "foxglove_msgs/msg/ImageAnnotations",
        circles=[
            T["foxglove_msgs/msg/CircleAnnotation"](
                timestamp=ts,
                position=point2(x=3.0, y=4.0),
                diameter=5.0,
                thickness=1.0,
                fill_color=color(r=1.0, g=0.0, b=0.0, a=0.5),
                outline_color=color(r=0.0, g=1.0, b=0.0, a=1.0),
            )
        ],
        points=[
            T["foxglove_msgs/msg/PointsAnnotation"](
                timestamp=ts,
                type=3,
                points=[point2(x=1.0, y=1.0), point2(x=2.0, y=3.0)],
                outline_color=color(r=0.0, g=0.0, b=1.0, a=1.0),
                outline_colors=[],
                fill_color=color(r=0.0, g=0.0, b=0.0, a=0.0),
                thickness=2.0,
            )
        ],
        labels=[
            T["foxglove_msgs/msg/TextAnnotation"](
                timestamp=ts,
                position=point2(x=5.0, y=6.0),
                text="hand",
                font_size=12.0,
                text_color=color(r=1.0, g=1.0, b=1.0, a=1.0),
                background_color=color(r=0.0, g=0.0, b=0.0, a=0.5),
            )
        ],
    )
    quat = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    poses = [
        T["geometry_msgs/msg/PoseStamped"](
            header=header(j, "stereo_left_optical"),
            pose=T["geometry_msgs/msg/Pose"](position=point(j * 0.1, 0.2, 1.0), orientation=quat),
        )
        for j in range(3)
    ]
    add(
        2,
        "/tpi/plan/path",
        "nav_msgs/msg/Path",
        header=header(2, "stereo_left_optical"),
        poses=poses,
    )
    add(
        2,
        "/tpi/plan/pose",
        "geometry_msgs/msg/PoseStamped",
        header=poses[2].header,
        pose=poses[2].pose,
    )
    return out


def plain(value: object) -> object:
    """A message of any decoder (rosbags, mcap_ros2, mcap_ros1/genpy) as plain Python data.

    Field names are lower-cased (ROS 1 CameraInfo says ``K``), times become ns, and the ROS 1
    ``Header.seq`` is dropped, so the same content compares equal whatever decoded it. rosbags
    lists constants as dataclass fields with defaults; those are skipped.
    """
    if isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, bytes | bytearray):
        return list(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    names = (
        [f.name for f in dataclasses.fields(value) if f.default is dataclasses.MISSING]
        if dataclasses.is_dataclass(value)
        else list(value.__slots__)  # type: ignore[attr-defined]
    )
    fields = {n.lower(): getattr(value, n) for n in names if not n.startswith("_")}
    fields.pop("seq", None)
    for sec, nsec in (("sec", "nanosec"), ("secs", "nsecs")):
        if set(fields) == {sec, nsec}:
            return int(fields[sec]) * 10**9 + int(fields[nsec])
    return {k: plain(v) for k, v in fields.items()}
