"""Which topics of a log hold the stereo cameras, their calibration, trackers and labels.

Discovery goes by message type first and topic name second: image topics are ``Image`` or
``CompressedImage``, their side comes from a ``left``/``right`` word in the name, and each
camera's ``CameraInfo`` is the one that shares most of the image topic's namespace. Explicit
topics (``--left/--right`` or a config file) replace what discovery would pick.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

from tpi_logs.errors import LogError
from tpi_logs.logs.read import TopicInfo
from tpi_logs.template import CAMERAS

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TRACKED = "tpi_msgs/msg/TrackedMarkers"
DEMO_INFO = "tpi_msgs/msg/DemoInfo"
WAYPOINTS = "tpi_msgs/msg/Waypoints"

IGNORED_PREFIXES: tuple[str, ...] = ("/tpi/ground_truth", "/tpi/plan")
"""Never read by ingest: ground truth is for tests and evaluation, plans are our own output."""

MARKER_SOURCES: tuple[str, ...] = ("auto", "images", "tracker")


@dataclass(frozen=True)
class CameraStreams:
    """The topics of one camera; any may be missing."""

    image: str | None = None
    info: str | None = None
    markers: str | None = None  # pre-tracked markers of an external tracker


@dataclass(frozen=True)
class StreamSet:
    """What ingest reads from one log, and where the markers come from."""

    cameras: dict[str, CameraStreams]
    demo_info: str | None
    waypoints: str | None
    marker_source: str  # "images" (our colour segmentation) or "tracker" (pre-tracked topics)

    def topics(self) -> tuple[str, ...]:
        """Every topic the stream pass reads, sorted."""
        names = {self.demo_info, self.waypoints}
        for cam in self.cameras.values():
            names |= {cam.info, cam.markers if self.marker_source == "tracker" else None}
            names.add(cam.image)
        return tuple(sorted(n for n in names if n))

    def usage(self) -> dict[str, str]:
        """What each used topic is for, as ``info`` prints it."""
        used: dict[str, str] = {}
        for side, cam in self.cameras.items():
            if cam.image:
                what = "markers and scene" if self.marker_source == "images" else "scene"
                used[cam.image] = f"{side} images ({what})"
            if cam.info:
                used[cam.info] = f"{side} calibration"
            if cam.markers:
                used[cam.markers] = (
                    f"{side} markers" if self.marker_source == "tracker" else "not used (images)"
                )
        if self.demo_info:
            used[self.demo_info] = "labels"
        if self.waypoints:
            used[self.waypoints] = "given waypoints"
        return used


@dataclass(frozen=True)
class Overrides:
    """Topics and choices the user names instead of discovery (``--left/--right``, config)."""

    left: str | None = None
    right: str | None = None
    left_info: str | None = None
    right_info: str | None = None
    left_markers: str | None = None
    right_markers: str | None = None
    marker_source: str = "auto"

    def merged(self, other: Overrides) -> Overrides:
        """``other``'s explicit values over these (command line over config file)."""
        values = {k: v for k, v in vars(other).items() if v is not None and v != "auto"}
        return replace(self, **values)


def side_of(name: str) -> str | None:
    """``left`` or ``right`` if exactly one of the two words is in the topic name."""
    words = set(re.split(r"[^a-z0-9]+", name.lower()))
    sides = [side for side in CAMERAS if side in words]
    return sides[0] if len(sides) == 1 else None


def _shared_depth(a: str, b: str) -> int:
    depth = 0
    for x, y in zip(a.strip("/").split("/"), b.strip("/").split("/"), strict=False):
        if x != y:
            break
        depth += 1
    return depth


def discover(
    path: Path, topics: Mapping[str, TopicInfo], overrides: Overrides | None = None
) -> StreamSet:
    """The streams of one log; raises ``LogError`` only for contradictory overrides."""
    ov = overrides or Overrides()
    if ov.marker_source not in MARKER_SOURCES:
        raise LogError(path, f"marker source {ov.marker_source!r} is not one of {MARKER_SOURCES}")
    usable = {n: t for n, t in topics.items() if not n.startswith(IGNORED_PREFIXES)}

    def of_type(*types: str) -> list[TopicInfo]:
        return [t for t in usable.values() if t.msgtype in types]

    def named(name: str | None, types: tuple[str, ...], flag: str) -> str | None:
        if name is None:
            return None
        if name not in topics:
            raise LogError(path, f"topic {name} (from {flag}) is not in the log")
        if topics[name].msgtype not in types:
            raise LogError(
                path, f"topic {name} (from {flag}) is {topics[name].msgtype}, expected {types[0]}"
            )
        return name

    cameras: dict[str, CameraStreams] = {}
    for side in CAMERAS:
        image = named(getattr(ov, side), (IMAGE, COMPRESSED), f"--{side}") or _pick_image(
            path, side, of_type(IMAGE, COMPRESSED)
        )
        info = named(getattr(ov, f"{side}_info"), (CAMERA_INFO,), f"{side}_info") or _pick_near(
            side, image, of_type(CAMERA_INFO)
        )
        markers = named(getattr(ov, f"{side}_markers"), (TRACKED,), f"{side}_markers")
        markers = markers or _pick_near(side, image, of_type(TRACKED))
        cameras[side] = CameraStreams(image=image, info=info, markers=markers)
    source = ov.marker_source
    if source == "auto":
        have_images = all(c.image for c in cameras.values())
        have_tracker = all(c.markers for c in cameras.values())
        source = "tracker" if have_tracker and not have_images else "images"
    demo = of_type(DEMO_INFO)
    waypoints = of_type(WAYPOINTS)
    return StreamSet(
        cameras=cameras,
        demo_info=demo[0].name if demo else None,
        waypoints=waypoints[0].name if waypoints else None,
        marker_source=source,
    )


def _pick_image(path: Path, side: str, images: list[TopicInfo]) -> str | None:
    """The raw image topic of ``side``: ``Image`` over ``CompressedImage``, ``raw`` over others."""
    mine = [t for t in images if side_of(t.name) == side]
    if not mine:
        return None
    mine.sort(key=lambda t: (t.msgtype != IMAGE, "raw" not in t.name.lower(), t.name))
    best = mine[0]
    ties = [
        t.name
        for t in mine[1:]
        if (t.msgtype, "raw" in t.name) == (best.msgtype, "raw" in best.name)
    ]
    if ties:
        raise LogError(
            path,
            f"several {side} image topics ({best.name}, {', '.join(ties)}); name one with --{side}",
        )
    return best.name


def _pick_near(side: str, image: str | None, candidates: list[TopicInfo]) -> str | None:
    """The candidate of ``side`` sharing the deepest namespace with the image topic."""
    mine = [t.name for t in candidates if side_of(t.name) in (side, None)]
    if image is not None:
        mine.sort(key=lambda n: (-_shared_depth(n, image), side_of(n) != side, n))
        if mine and (_shared_depth(mine[0], image) > 0 or side_of(mine[0]) == side):
            return mine[0]
        return None
    mine = [n for n in mine if side_of(n) == side]
    return sorted(mine)[0] if mine else None


def require_stereo(path: Path, streams: StreamSet, topics: Mapping[str, TopicInfo]) -> None:
    """Raise ``LogError`` naming what is missing for a stereo template."""
    cams = streams.cameras
    source = streams.marker_source
    for side in CAMERAS:
        other = "right" if side == "left" else "left"
        need = cams[side].image if source == "images" else cams[side].markers
        if need is None:
            have = cams[other].image or cams[other].markers
            if have:
                raise LogError(path, f"no stereo pair: only the {other} camera ({have})")
            raise LogError(path, f"no stereo cameras found{_wrong_types(topics)}")
        if cams[side].info is None:
            raise LogError(path, f"missing calibration: no CameraInfo for the {side} camera")


def _wrong_types(topics: Mapping[str, TopicInfo]) -> str:
    """A hint naming camera-like topics that carry another message type."""
    odd = [
        f"{t.name} is {t.msgtype}"
        for t in topics.values()
        if side_of(t.name) and "image" in t.name and t.msgtype not in (IMAGE, COMPRESSED)
    ]
    return f" ({'; '.join(odd)})" if odd else " (no Image or CompressedImage topics)"
