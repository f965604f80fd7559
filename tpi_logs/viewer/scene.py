"""Replay a log (input, task or planned output) into a recording, one message at a time.

Messages are streamed from :class:`LogReader` and logged as they come, so memory stays flat
however long the log; rerun's file sink writes chunks as they fill. What cannot be shown is
reported per topic (message types, image encodings), never an error; a file that cannot be
read is a ``LogError``.
"""

from __future__ import annotations

import re
from collections import deque
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from tpi_logs.errors import LogError
from tpi_logs.ingest.discover import discover, side_of
from tpi_logs.logs.decode import ENCODINGS, calibration, image_rgb, split_side_by_side, stamp_ns
from tpi_logs.logs.read import LogReader, Message
from tpi_logs.template import CAMERAS, MARKERS
from tpi_logs.viewer.frames import FrameClock, StereoFrames
from tpi_logs.viewer.layout import (
    GROUND_TRUTH_COLOUR,
    PLAN_COLOURS,
    camera_entity,
    log_facts,
    marker_colour,
    set_step_time,
)
from tpi_logs.viewer.model import log_camera, points, strips
from tpi_logs.vision.markers import detect_markers, kernel_pays
from tpi_logs.vision.undistort import distort_points

FLUSH_EVERY = 256
"""Images between flushes: waiting for rerun's writer bounds its queue (memory stays flat)."""
TRACK_TAIL = 100
"""Positions kept per marker track (5 s at 20 Hz): bounded memory, O(n) logging."""
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
MEDIA_TYPES = {"jpeg": "image/jpeg", "jpg": "image/jpeg", "png": "image/png"}
Progress = Callable[[int, int], None]
HANDLERS = {
    "sensor_msgs/msg/Image": "image",
    "sensor_msgs/msg/CompressedImage": "image",
    "sensor_msgs/msg/CameraInfo": "camera_info",
    "tpi_msgs/msg/TrackedMarkers": "markers",
    "tpi_msgs/msg/Waypoints": "waypoints",
    "tpi_msgs/msg/DemoInfo": "demo_info",
    "tpi_msgs/msg/PlanInfo": "plan_info",
    "tpi_msgs/msg/ControlPairs": "control_pairs",
    "nav_msgs/msg/Path": "path",
    "geometry_msgs/msg/PoseStamped": "pose",
    "foxglove_msgs/msg/ImageAnnotations": "annotations",
}
"""Message types the replay shows, and the method of ``_Replay`` that logs each."""


@dataclass
class SceneSummary:
    """What a replay showed: image frames per camera, messages logged, topics skipped (why)."""

    path: Path
    frames: dict[str, int] = field(default_factory=dict)
    messages: int = 0
    skipped: dict[str, str] = field(default_factory=dict)
    spaces: set[str] = field(default_factory=set)  # 2-D spaces besides the cameras' (plan/left)
    facts: list[str] = field(default_factory=list)  # facts documents logged (facts/plan, ...)
    sizes: dict[str, tuple[int, int]] = field(default_factory=dict)  # camera → (width, height)

    def describe(self) -> str:
        """One line for the terminal."""
        cams = ", ".join(f"{c} {n} frames" for c, n in sorted(self.frames.items())) or "no cameras"
        text = f"{self.path}: {self.messages} messages shown ({cams})"
        if self.skipped:
            text += "; skipped " + "; ".join(f"{t} ({why})" for t, why in self.skipped.items())
        return text


def camera_name(topic: str) -> str:
    """``left``/``right`` from the topic, else its last meaningful name part."""
    side = side_of(topic)
    if side:
        return side
    generic = {"image_raw", "image_rect", "image", "compressed", "camera_info", "markers"}
    parts = [p for p in topic.strip("/").split("/") if p not in generic]
    return _entity_name(parts[-1] if parts else "camera")


def _entity_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_\-]+", "_", text).strip("_") or "unnamed"


class _Replay:
    """The state of one replay: per-camera pinholes seen, marker tails, the frame clock."""

    def __init__(
        self,
        rec: rr.RecordingStream,
        summary: SceneSummary,
        has_images: bool,
        detect: set[str],
        names: Mapping[str, str] | None = None,
        tolerance_ns: int | None = None,
        compiled: bool = True,
        split: Collection[str] = (),
        projections: Mapping[str, np.ndarray] | None = None,
    ) -> None:
        self.names = dict(names or {})  # topic -> camera, from the log selection
        self.projections = dict(projections or {})  # CameraInfo topic -> P replacing its own
        self.split = set(split)  # side-by-side topics: left half the left camera, right the right
        self.rec = rec
        self.summary = summary
        self.has_images = has_images
        self.detect = detect
        self.compiled = compiled  # detect_markers' kernel (False: its twin, the same positions)
        self.clock = FrameClock(tolerance_ns)
        self.frame = 0
        self.stereo = StereoFrames()
        self.pinholes: dict[str, np.ndarray] = {}
        self.tails: dict[str, deque[np.ndarray]] = {}
        self.pending_pairs: dict[str, list[list[np.ndarray]]] = {}  # until the camera's info

    def handle(self, message: Message, msg: Any) -> None:
        msgtype = message.msgtype
        stamp = stamp_ns(msg) if hasattr(msg, "header") else 0
        stamp = stamp or message.stamp_ns  # a header stamp never set: the log time
        opens = msgtype in IMAGE_TYPES or not self.has_images
        source = message.topic if msgtype in IMAGE_TYPES else None
        self.frame = self.clock.frame(stamp, opens=opens, source=source)
        set_step_time(self.rec, self.frame, stamp)
        getattr(self, HANDLERS[msgtype])(message, msg)
        self.summary.messages += 1

    def image(self, message: Message, msg: Any) -> None:
        if message.topic in self.split:
            self._split_image(message, msg)
            return
        camera = self.names.get(message.topic) or camera_name(message.topic)
        entity = f"{camera_entity(camera)}/image"
        where = f"{self.summary.path}: {message.topic}"
        if hasattr(msg, "format"):
            fmt = str(msg.format).lower()
            media = next((m for key, m in MEDIA_TYPES.items() if key in fmt), None)
            if media is None:
                self.summary.skipped[message.topic] = f"image format {fmt!r} is not shown"
                return
            self.rec.log(entity, rr.EncodedImage(contents=bytes(msg.data), media_type=media))
            rgb = image_rgb(msg, where) if camera in self.detect else None
        else:
            if str(msg.encoding).lower() not in ENCODINGS:
                self.summary.skipped[message.topic] = f"image encoding {msg.encoding!r} not shown"
                return
            rgb = image_rgb(msg, where)
            self.rec.log(entity, rr.Image(rgb))
        self._shown(camera, rgb)

    def _shown(self, camera: str, rgb: np.ndarray | None) -> None:
        """Count a camera's frame; find and triangulate its markers (``detect``)."""
        if rgb is not None and camera in self.detect:
            raw = detect_markers(rgb, compiled=self.compiled)
            self._marker_points(camera_entity(camera), MARKERS, raw, truth=False)
            self._triangulated(camera, raw, rectified=False)
        self.summary.frames[camera] = self.summary.frames.get(camera, 0) + 1
        if sum(self.summary.frames.values()) % FLUSH_EVERY == 0:
            self.rec.flush()

    def _split_image(self, message: Message, msg: Any) -> None:
        """A side-by-side frame: its left half is the left camera's image, its right half the
        right camera's (an odd width is a ``LogError``)."""
        where = f"{self.summary.path}: {message.topic}"
        if not hasattr(msg, "format") and str(msg.encoding).lower() not in ENCODINGS:
            self.summary.skipped[message.topic] = f"image encoding {msg.encoding!r} not shown"
            return
        rgb = image_rgb(msg, where)
        halves = split_side_by_side(rgb, f"{where}, frame at {message.stamp_ns / 1e9:.3f} s")
        for camera, half in zip(CAMERAS, halves, strict=True):
            self.rec.log(f"{camera_entity(camera)}/image", rr.Image(half))
            self._shown(camera, half)

    def camera_info(self, message: Message, msg: Any) -> None:
        camera = self.names.get(message.topic) or camera_name(message.topic)
        calib = calibration(msg, f"{self.summary.path}: {message.topic}")
        if message.topic in self.projections:  # the baseline /tf_static gives
            calib = replace(calib, P=np.asarray(self.projections[message.topic]))
        key = np.concatenate([calib.K.ravel(), calib.P.ravel(), [calib.width, calib.height]])
        if camera not in self.pinholes or not np.array_equal(self.pinholes[camera], key):
            self.rec.log("world", rr.ViewCoordinates.RDF, static=True)
            log_camera(self.rec, camera, calib, rectified=False)
            self.pinholes[camera] = key
        self.stereo.calibrations[camera] = calib
        self.summary.sizes[camera] = (int(calib.width), int(calib.height))
        for pairs in self.pending_pairs.pop(camera, []):
            self._log_pairs(camera, pairs)

    def _root(self, topic: str) -> tuple[str, bool]:
        """Where a topic's entities go, and whether it is ground truth.

        The camera's 2-D space for a ``left``/``right`` topic, else the 3-D world; then
        ``ground_truth`` for ground-truth topics, or the topic's place under ``/tpi/plan`` (e.g.
        ``/tpi/plan/alternatives/2/path`` → ``world/plan/alternatives/2``).
        """
        side = side_of(topic)
        base = camera_entity(side) if side else "world"
        parts = topic.strip("/").split("/")
        if "ground_truth" in parts:
            return f"{base}/ground_truth", True
        if parts[:2] == ["tpi", "plan"]:
            return "/".join([base, *(p for p in parts[1:-1] if p != side)]), False
        return base, False

    def markers(self, message: Message, msg: Any) -> None:
        root, truth = self._root(message.topic)
        side = side_of(message.topic)
        names = [_entity_name(str(n)) for n in msg.names]
        xyz = np.array([[p.x, p.y, p.z] for p in msg.positions], dtype=np.float64).reshape(-1, 3)
        xyz = xyz[:, :2] if side else xyz
        if len(msg.visible) == len(xyz):
            xyz[~np.asarray(msg.visible, dtype=bool)] = np.nan
        cal = self.stereo.calibrations.get(side or "")
        shown = distort_points(xyz, cal) if side and msg.rectified and cal else xyz  # raw px
        self._marker_points(root, names, shown, truth=truth)
        if side and _is_tracker(message.topic, message.msgtype):
            self._triangulated(side, xyz, rectified=bool(msg.rectified))

    def _marker_points(
        self, root: str, names: Sequence[str], positions: np.ndarray, *, truth: bool
    ) -> None:
        """Each marker as a labelled point (cleared where NaN) and the tail of its track."""
        dim = positions.shape[-1]
        for name, at in zip(names, positions, strict=True):
            colour = GROUND_TRUTH_COLOUR if truth else marker_colour(name)
            entity = f"{root}/markers/{name}"
            if not np.isfinite(at).all():
                self.rec.log(entity, rr.Clear(recursive=False))
                continue
            radius = 1.5 if dim == 2 else 0.004
            self.rec.log(  # labels on hover only: four markers close together overlap
                entity, points(at, colors=colour, labels=name, radii=radius, show_labels=False)
            )
            tail = self.tails.setdefault(entity, deque(maxlen=TRACK_TAIL))
            tail.append(at)
            if len(tail) > 1:
                self.rec.log(f"{root}/tracks/{name}", strips([np.array(tail)], colors=colour))

    def _triangulated(self, camera: str, pixels: np.ndarray, *, rectified: bool) -> None:
        """Once both cameras' markers of this frame are in, their 3-D points under ``world``."""
        xyz = self.stereo.add(camera, self.frame, pixels, rectified=rectified)
        if xyz is not None and len(xyz) == len(MARKERS):
            self._marker_points("world", MARKERS, xyz, truth=False)

    def waypoints(self, message: Message, msg: Any) -> None:
        root, truth = self._root(message.topic)
        dim = 2 if side_of(message.topic) else 3
        if msg.points:
            xyz = np.array([[p.x, p.y, p.z][:dim] for p in msg.points], dtype=np.float64)
            radii = np.asarray(msg.tolerances, dtype=np.float64)
            radii = radii if len(radii) == len(xyz) else None
            colour = GROUND_TRUTH_COLOUR if truth else PLAN_COLOURS["waypoints"]
            self.rec.log(f"{root}/waypoints", points(xyz, radii=radii, colors=colour))
        if msg.obstacle_centres:
            centres = np.array([[p.x, p.y, p.z] for p in msg.obstacle_centres], dtype=np.float64)
            radii = np.asarray(msg.obstacle_radii, dtype=np.float64)
            colour = PLAN_COLOURS["obstacles"]
            shape = (
                points(centres[:, :2], radii=radii, colors=colour)
                if dim == 2
                else rr.Ellipsoids3D(centers=centres, half_sizes=np.c_[radii, radii, radii],
                                     colors=colour)
            )  # fmt: skip
            self.rec.log(f"{root}/obstacles", shape)

    def demo_info(self, message: Message, msg: Any) -> None:
        text = (
            f"{msg.kind}: experiment {msg.experiment}, subject {msg.subject}, trial "
            f"{msg.trial}, seed {msg.seed}, scene {msg.scene!r}, by {msg.generator}"
        )
        self.rec.log("log", rr.TextLog(text, level=rr.TextLogLevel.INFO))

    def plan_info(self, message: Message, msg: Any) -> None:
        """The plan's facts as a table (``facts/plan``, ``facts/alternatives/<rank>``)."""
        from tpi_logs.labels import fixed, key_label, split_key

        root, _ = self._root(message.topic)
        name = "/".join(root.split("/")[2:]) or "plan"  # world/plan/alternatives/2 → …/2
        rows = [
            ("template", str(msg.template_id)),
            ("space, route", f"{msg.space}, {msg.route}"),
            ("λ, cloud radius", f"{msg.lam:g}, {msg.radius:g}"),
            ("nearest features k", str(msg.k)),
            ("IPA iterations", f"{msg.ipa_iterations} (converged: {bool(msg.converged)})"),
        ]
        rows += [
            (key_label(str(n)), fixed(float(v), split_key(str(n))[0]))
            for n, v in zip(msg.metric_names, msg.metric_values, strict=False)
        ]
        title = "plan" if name == "plan" else name.replace("alternatives/", "alternative ")
        notes = [f"warning: {w}" for w in msg.warnings]
        self.summary.facts.append(log_facts(self.rec, name, title, rows, notes))
        self.rec.log(
            "log",
            rr.TextLog(
                f"{message.topic}: plan from template {msg.template_id} ({msg.space}, route "
                f"{msg.route}, {msg.ipa_iterations} IPA iterations, converged {msg.converged})"
            ),
        )
        for warning in msg.warnings:
            self.rec.log("log", rr.TextLog(str(warning), level=rr.TextLogLevel.WARN))

    def control_pairs(self, message: Message, msg: Any) -> None:
        """Image pairs on the camera's raw frames (distorted once its calibration is known)."""
        camera = str(msg.camera)
        dim = 2 if camera else 3
        pairs = [
            np.array([[a.x, a.y, a.z][:dim], [b.x, b.y, b.z][:dim]])
            for a, b in zip(msg.template_points, msg.task_points, strict=False)
        ]
        if not pairs:
            return
        if not camera:
            self.rec.log("world/plan/control_pairs", strips(pairs, colors=PLAN_COLOURS["mapped"]))
        elif camera in self.stereo.calibrations:
            self._log_pairs(camera, pairs)
        else:
            self.pending_pairs.setdefault(camera, []).append(pairs)

    def _log_pairs(self, camera: str, pairs: list[np.ndarray]) -> None:
        cal = self.stereo.calibrations.get(camera)
        raw = [distort_points(pair, cal) for pair in pairs] if cal else pairs  # → raw px
        self.rec.log(
            f"{camera_entity(camera)}/plan/control_pairs",
            strips(raw, colors=PLAN_COLOURS["mapped"]),
            static=True,
        )

    def _leaf(self, topic: str) -> str:
        """The entity of a whole-topic shape: under its plan root, or ``world/paths/<topic>``."""
        root, _ = self._root(topic)
        if root == "world":
            return f"world/paths/{_entity_name(topic)}"
        return f"{root}/{_entity_name(topic.rsplit('/', 1)[-1])}"

    def path(self, message: Message, msg: Any) -> None:
        xyz = np.array(
            [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses],
            dtype=np.float64,
        ).reshape(-1, 3)
        self.rec.log(self._leaf(message.topic), strips([xyz], colors=PLAN_COLOURS["route"]))

    def pose(self, message: Message, msg: Any) -> None:
        at = msg.pose.position
        self.rec.log(
            self._leaf(message.topic),
            points(np.array([at.x, at.y, at.z]), colors=PLAN_COLOURS["route"], radii=0.005),
        )

    def annotations(self, message: Message, msg: Any) -> None:
        """Foxglove image annotations (raw px) drawn in their camera's image space."""
        root = f"{self._root(message.topic)[0]}/annotations"
        dots, dot_colours, dot_radii, lines, line_colours = [], [], [], [], []
        for shape in msg.points:
            xy = np.array([[p.x, p.y] for p in shape.points], dtype=np.float64).reshape(-1, 2)
            colour = _rgba(shape.outline_color)
            if shape.type == 1:  # POINTS
                dots.append(xy)
                dot_colours += [colour] * len(xy)
                dot_radii += [max(shape.thickness, 1.0) / 2] * len(xy)
            elif shape.type == 4:  # LINE_LIST: pairs
                lines += [xy[i : i + 2] for i in range(0, len(xy) - 1, 2)]
                line_colours += [colour] * (len(xy) // 2)
            elif len(xy) > 1:  # LINE_STRIP, or LINE_LOOP closed
                lines.append(np.vstack([xy, xy[:1]]) if shape.type == 2 else xy)
                line_colours.append(colour)
        for circle in msg.circles:
            dots.append(np.array([[circle.position.x, circle.position.y]]))
            dot_colours.append(_rgba(circle.outline_color))
            dot_radii.append(circle.diameter / 2)
        positions = np.vstack(dots) if dots else np.zeros((0, 2))
        self.rec.log(f"{root}/points", rr.Points2D(positions, colors=dot_colours, radii=dot_radii))
        self.rec.log(f"{root}/lines", rr.LineStrips2D(lines, colors=line_colours))
        texts = [(label.position.x, label.position.y, str(label.text)) for label in msg.labels]
        self.rec.log(
            f"{root}/labels",
            rr.Points2D([t[:2] for t in texts], labels=[t[2] for t in texts], radii=0.0),
        )


def _is_tracker(topic: str, msgtype: str) -> bool:
    """A tracker's 2-D markers of one camera (not ground truth, not a plan)."""
    parts = topic.strip("/").split("/")
    return (
        msgtype == "tpi_msgs/msg/TrackedMarkers"
        and side_of(topic) is not None
        and "ground_truth" not in parts
        and parts[:2] != ["tpi", "plan"]
    )


def _rgba(colour: Any) -> np.ndarray:
    """A foxglove ``Color`` (0..1 floats) as 8-bit RGBA."""
    values = np.array([colour.r, colour.g, colour.b, colour.a], dtype=np.float64)
    return np.round(255 * np.clip(values, 0.0, 1.0)).astype(np.uint8)


def log_scene_log(
    rec: rr.RecordingStream,
    path: Path,
    *,
    detect: bool = True,
    progress: Progress | None = None,
    skip: Collection[str] = (),
    names: Mapping[str, str] | None = None,
    tolerance_ns: int | None = None,
    split: Collection[str] | None = None,
    projections: Mapping[str, np.ndarray] | None = None,
) -> SceneSummary:
    """Stream every message of the log at ``path`` that can be shown into ``rec``.

    Images go to their camera (JPEG/PNG frames logged encoded), CameraInfo sets the camera's
    pinhole and place in the rig, markers and waypoints become points (ground truth under its
    own ``ground_truth`` entity), plan topics become plan entities and metrics. With ``detect``
    the markers are found in the images of each camera that has no tracker topic
    (``vision.markers``), and both cameras' markers are triangulated into ``world/markers``.
    Topics in ``skip`` are left out (e.g. overlays the caller draws itself; image topics there,
    the other cameras of a record-all log, are named in the summary), and so are image
    annotations naming neither camera (``/tpi/plan/side_by_side/annotations``, drawn on a
    side-by-side frame the viewer shows as its two cameras with their own overlays); ``names`` maps
    topics to camera names (the log selection's pair), else names say; ``tolerance_ns`` is
    the stereo pairing tolerance (None: ``FrameClock``'s, from the frame period). ``split``
    topics hold both cameras side by side: each frame is shown as the left and right cameras'
    images (None: the side-by-side topic discovery finds, ``ingest.discover``).
    ``projections`` replace the ``P`` of the CameraInfo topics they name (a baseline from
    ``/tf_static``). Returns what was shown and which topics were skipped.
    """
    summary = SceneSummary(Path(path))
    with LogReader(Path(path)) as reader:
        shown = []
        for topic, info in reader.topics.items():
            if topic in skip:
                if info.msgtype in IMAGE_TYPES:  # another camera of a record-all log
                    why = "an image topic beside the stereo pair; --left/--right choose"
                    summary.skipped[topic] = why
                continue
            if HANDLERS.get(info.msgtype) == "annotations" and side_of(topic) is None:
                summary.skipped[topic] = "image annotations of no left or right camera's image"
            elif info.msgtype in HANDLERS:
                shown.append(topic)
            else:
                summary.skipped[topic] = f"{info.msgtype} is not shown"
        images = [t for t in shown if reader.topics[t].msgtype in IMAGE_TYPES]
        has_images = bool(images)
        if not has_images:
            summary.skipped.setdefault("cameras", "no image topics in the log")
        tracked = {side_of(t) for t, i in reader.topics.items() if _is_tracker(t, i.msgtype)}
        named = dict(names or {})
        split = set(_discovered_split(Path(path), reader.topics) if split is None else split)
        cameras = {named.get(t) or camera_name(t) for t in images if t not in split}
        cameras |= set(CAMERAS) if split & set(images) else set()
        detected = cameras - tracked if detect else set()
        compiled = kernel_pays(sum(reader.topics[t].count for t in images))
        replay = _Replay(
            rec, summary, has_images, detected, named, tolerance_ns, compiled, split, projections
        )
        total = sum(reader.topics[t].count for t in shown)
        for done, message in enumerate(reader.messages(shown), start=1):
            replay.handle(message, reader.decode(message))
            if progress is not None:
                progress(done, total)
        for camera, waiting in replay.pending_pairs.items():  # no CameraInfo: as written
            summary.skipped.setdefault(f"{camera} calibration", "control pairs drawn undistorted")
            for pairs in waiting:
                replay._log_pairs(camera, pairs)
    for topic, why in summary.skipped.items():
        rec.log(
            "log", rr.TextLog(f"skipped {topic}: {why}", level=rr.TextLogLevel.WARN), static=False
        )
    return summary


def _discovered_split(path: Path, topics: Mapping[str, Any]) -> tuple[str, ...]:
    """The side-by-side topic discovery reads in a log of no stereo pair, if any."""
    try:
        found = discover(path, topics).side_by_side
    except LogError:
        return ()
    return (found,) if found else ()
