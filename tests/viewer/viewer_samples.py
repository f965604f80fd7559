"""Real recordings read back with rerun's own reader; small real scene and plan logs."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader

from tests.factories import distorted_pair
from tpi_logs.template import (
    MARKERS,
)


@dataclass
class Entity:
    """What one entity holds in a recording: rows per timeline, static-ness, components."""

    rows: int = 0
    static: bool = False
    components: set[str] = field(default_factory=set)
    times: dict[str, list[int]] = field(default_factory=lambda: defaultdict(list))
    values: dict[str, list[object]] = field(default_factory=lambda: defaultdict(list))


@dataclass
class Recording:
    """An .rrd file as rerun reads it back: its entities and its blueprint's entities."""

    entities: dict[str, Entity]
    blueprint_entities: set[str]
    blueprint_components: set[str]
    views: set[tuple[str, str]]  # (view class, space origin) of the blueprint

    def frames(self, entity: str, timeline: str = "frame") -> list[int]:
        return sorted(self.entities[entity].times[timeline])


def read_rrd(path: Path) -> Recording:
    """Read every chunk of the file with ``rerun.chunk.RrdReader`` (the 0.41 reader)."""
    reader = RrdReader(path)
    entities: dict[str, Entity] = defaultdict(Entity)
    for chunk in reader.stream():
        entity = entities[chunk.entity_path]
        entity.rows += chunk.num_rows
        entity.static = entity.static or chunk.is_static
        batch = chunk.to_record_batch()
        for name in chunk.timeline_names:
            values = batch.column(name).cast("int64").to_pylist()
            entity.times[name].extend(v for v in values if v is not None)
        for name in batch.schema.names:
            if ":" in name:
                entity.components.add(name)
                if not name.endswith((":buffer", ":blob")):  # pixels stay unread
                    entity.values[name].extend(batch.column(name).to_pylist())
    blueprint_entities: set[str] = set()
    blueprint_components: set[str] = set()
    views: set[tuple[str, str]] = set()
    for store in reader.blueprints():
        for chunk in reader.stream(store=store):
            blueprint_entities.add(chunk.entity_path)
            batch = chunk.to_record_batch()
            blueprint_components.update(batch.schema.names)
            if "ViewBlueprint:space_origin" in batch.schema.names:
                kinds = batch.column("ViewBlueprint:class_identifier").to_pylist()
                origins = batch.column("ViewBlueprint:space_origin").to_pylist()
                views.update((k[0], o[0]) for k, o in zip(kinds, origins, strict=True))
    return Recording(dict(entities), blueprint_entities, blueprint_components, views)


def by_step(rec: Recording, entity: str, timeline: str = "frame") -> dict[int, np.ndarray]:
    """Time → the positions logged then (one row per step)."""
    e = rec.entities[entity]
    column = next(c for c in e.values if c.endswith(":positions"))
    rows = e.values[column]
    return {
        t: np.array(r).reshape(len(r), -1) for t, r in zip(e.times[timeline], rows, strict=True)
    }


T0 = 1_700_000_000_000_000_000
STEP = 50_000_000  # 20 Hz


def write_scene_log(
    path: Path,
    fmt: str = "mcap",
    *,
    frames: int = 5,
    cameras: bool = True,
    compressed: bool = False,
    tracker: bool = False,
) -> Path:
    """A small real log: stereo frames, CameraInfo, markers, ground truth, labels, waypoints.

    With ``tracker`` also ``/tpi/markers/<camera>``: the true projections as rectified pixels.
    """
    from tpi_logs.logs.messages import header
    from tpi_logs.logs.schemas import typestore
    from tpi_logs.logs.write import LogWriter
    from tpi_logs.sample.record import camera_info, image_message

    T = typestore().types
    stereo = distorted_pair()

    def point(x: float, y: float, z: float = 0.0) -> object:
        return T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z))

    def markers(
        ns: int, frame: str, xyz: np.ndarray, visible: list[bool], rectified: bool = False
    ) -> object:
        return T["tpi_msgs/msg/TrackedMarkers"](
            header=header(ns, frame),
            names=list(MARKERS),
            positions=[point(*p) for p in xyz],
            visible=np.array(visible),
            rectified=rectified,
        )

    with LogWriter(path, fmt) as log:
        log.write(
            "/tpi/demo_info",
            "tpi_msgs/msg/DemoInfo",
            T["tpi_msgs/msg/DemoInfo"](
                header=header(T0, ""),
                kind="demonstration",
                experiment=1,
                subject=2,
                trial=1,
                seed=0,
                scene="test",
                generator="tests",
            ),
            T0,
        )
        log.write(
            "/tpi/waypoints",
            "tpi_msgs/msg/Waypoints",
            T["tpi_msgs/msg/Waypoints"](
                header=header(T0, "stereo_left_optical"),
                points=[point(0.0, 0.01, 0.41)],
                tolerances=np.array([0.01]),
                obstacle_centres=[point(0.01, 0.0, 0.42)],
                obstacle_radii=np.array([0.01]),
            ),
            T0,
        )
        for i in range(frames):
            ns = T0 + i * STEP
            xyz = np.array([[-0.1 + 0.02 * i, 0.0, 0.4]] * 4) + np.arange(4)[:, None] * 0.01
            log.write(
                "/tpi/ground_truth/markers",
                "tpi_msgs/msg/TrackedMarkers",
                markers(ns, "stereo_left_optical", xyz, [True] * 4),
                ns,
            )
            for cam, calib in (("left", stereo.left), ("right", stereo.right)):
                frame = f"stereo_{cam}_optical"
                if cameras:
                    pixels = np.full((240, 320, 3), (40 * i) % 256, dtype=np.uint8)
                    topic = f"/stereo/{cam}/image_raw" + ("/compressed" if compressed else "")
                    msgtype = "CompressedImage" if compressed else "Image"
                    image = image_message(pixels, ns, frame, compressed)
                    log.write(topic, f"sensor_msgs/msg/{msgtype}", image, ns)
                    info = camera_info(calib, ns)
                    log.write(f"/stereo/{cam}/camera_info", "sensor_msgs/msg/CameraInfo", info, ns)
                X = np.concatenate([xyz, np.ones((4, 1))], axis=1) @ calib.P.T
                uv = np.concatenate([X[:, :2] / X[:, 2:], np.zeros((4, 1))], axis=1)
                log.write(
                    f"/tpi/ground_truth/{cam}/markers",
                    "tpi_msgs/msg/TrackedMarkers",
                    markers(ns, frame, uv, [True, True, i % 2 == 0, True]),
                    ns,
                )
                if tracker:
                    log.write(
                        f"/tpi/markers/{cam}",
                        "tpi_msgs/msg/TrackedMarkers",
                        markers(ns, frame, uv, [True] * 4, rectified=True),
                        ns,
                    )
    return path


def write_plan_log(path: Path, *, steps: int = 4) -> Path:
    """The /tpi/plan channels of an output log: info, control pairs, path, poses, overlays."""
    from tpi_logs.logs import messages
    from tpi_logs.logs.schemas import typestore
    from tpi_logs.logs.write import LogWriter

    T = typestore().types

    def header(ns: int, frame: str = "stereo_left_optical") -> object:
        return messages.header(ns, frame)

    def point(xyz: np.ndarray) -> object:
        x, y, z = (float(v) for v in np.resize(np.append(xyz, 0.0), 3))
        return T["geometry_msgs/msg/Point"](x=x, y=y, z=z)

    colour = T["foxglove_msgs/msg/Color"](r=1.0, g=0.5, b=0.0, a=1.0)
    hand = np.stack([np.linspace(0, 0.05, steps), np.zeros(steps), np.full(steps, 0.4)], 1)
    stamps = [T0 + i * STEP for i in range(steps)]

    def pose(i: int) -> object:
        return T["geometry_msgs/msg/PoseStamped"](
            header=header(stamps[i]),
            pose=T["geometry_msgs/msg/Pose"](
                position=point(hand[i]),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
        )

    def info(metric: float) -> object:
        return T["tpi_msgs/msg/PlanInfo"](
            header=header(stamps[0], ""),
            template_id="abc",
            generator="tests",
            space="image",
            lam=0.0,
            radius=2.0,
            grid=1,
            route="dp",
            evidence="features",
            confidence=0.9,
            k=5,
            ipa_iterations=1,
            converged=False,
            warnings=["waypoint 0 missed by 4.2 px"],
            metric_names=["bending_energy"],
            metric_values=np.array([metric]),
            parameters_json="{}",
        )

    with LogWriter(path, "mcap") as log:
        log.write("/tpi/plan/info", "tpi_msgs/msg/PlanInfo", info(0.5), stamps[0])
        log.write("/tpi/plan/alternatives/2/info", "tpi_msgs/msg/PlanInfo", info(0.9), stamps[0])
        log.write(
            "/tpi/plan/left/control_pairs",
            "tpi_msgs/msg/ControlPairs",
            T["tpi_msgs/msg/ControlPairs"](
                header=header(stamps[0], ""),
                camera="left",
                template_points=[point(np.array([10.0, 20.0]))],
                task_points=[point(np.array([12.0, 21.0]))],
                roles=np.array([1], np.uint8),
            ),
            stamps[0],
        )
        log.write(
            "/tpi/plan/path",
            "nav_msgs/msg/Path",
            T["nav_msgs/msg/Path"](header=header(stamps[0]), poses=[pose(i) for i in range(steps)]),
            stamps[0],
        )
        for i in range(steps):
            log.write("/tpi/plan/pose", "geometry_msgs/msg/PoseStamped", pose(i), stamps[i])
            line = T["foxglove_msgs/msg/PointsAnnotation"](
                timestamp=messages.time_msg(stamps[i]),
                type=3,
                points=[T["foxglove_msgs/msg/Point2"](x=float(x), y=20.0) for x in range(3)],
                outline_color=colour,
                outline_colors=[],
                fill_color=colour,
                thickness=1.0,
            )
            dots = T["foxglove_msgs/msg/PointsAnnotation"](
                timestamp=messages.time_msg(stamps[i]),
                type=1,
                points=[T["foxglove_msgs/msg/Point2"](x=5.0, y=float(y)) for y in range(i + 1)],
                outline_color=colour,
                outline_colors=[],
                fill_color=colour,
                thickness=2.0,
            )
            circle = T["foxglove_msgs/msg/CircleAnnotation"](
                timestamp=messages.time_msg(stamps[i]),
                position=T["foxglove_msgs/msg/Point2"](x=1.0, y=2.0),
                diameter=6.0,
                thickness=1.0,
                fill_color=colour,
                outline_color=colour,
            )
            label = T["foxglove_msgs/msg/TextAnnotation"](
                timestamp=messages.time_msg(stamps[i]),
                position=T["foxglove_msgs/msg/Point2"](x=4.0, y=12.0),
                text=f"step {i}",
                font_size=10.0,
                text_color=colour,
                background_color=colour,
            )
            log.write(
                "/tpi/plan/left/annotations",
                "foxglove_msgs/msg/ImageAnnotations",
                T["foxglove_msgs/msg/ImageAnnotations"](
                    circles=[circle], points=[line, dots], labels=[label]
                ),
                stamps[i],
            )
    return path
