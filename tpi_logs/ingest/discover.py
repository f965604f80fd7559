"""Which topics of a log hold the stereo cameras, their calibration, trackers and labels.

Discovery goes by structure first and names second. A stereo pair is two image topics
(``Image`` or ``CompressedImage``) whose names differ only in the camera: a ``left``/``right``
word (``/stereo/left/image_raw``, ``/zed2/zed_node/left/image_rect_color``) or a camera number
(``/cam0``/``/cam1`` as Kalibr and EuRoC name them, ``/camera/infra1``/``infra2`` as RealSense
does; the lower number is the left camera). Depth, disparity and confidence topics, and
image_transport's ``compressedDepth`` beside an image, are never cameras. When a log holds
several pairs (``ros2 bag record -a``), the preference is, in order:

1. calibrated (each side has a CameraInfo in its namespace, or a calibration file is given);
2. colour over grey (grey: a mono encoding in the first message, else a gray/grey/mono name);
3. rectified (``rect`` in the name) over raw, unless the rectified pair's CameraInfo topics are
   a raw pair's too (image_proc's ``image_rect_color`` beside ``image_raw`` and the camera's one
   ``camera_info``, which calibrates the raw frames): then raw first;
4. ``Image`` (lossless) over ``CompressedImage``;
5. the driver's ``image_raw`` over other frames of the same kind (image_proc's ``image_color``).

Pairs still tied are ambiguous: the one-line error lists them and the flags that choose one.
Each camera's ``CameraInfo`` is the one that shares most of the image topic's namespace.
Explicit topics (``--left/--right`` or a config file) replace what discovery would pick; a
``--left`` alone brings its partner as the right camera.

A side-by-side topic holds both cameras in one frame (the ZED wrapper's
``.../stereo/image_rect_color`` and ``.../stereo_raw/image_raw_color``; its camera-level name is
one of ``SIDE_BY_SIDE_NAMES``): the left half is the left camera, the right half the right one.
Discovery reads it when the log holds no left/right pair (rectified over raw, ``Image`` over
``CompressedImage``; ties are ambiguous), or when ``--side-by-side TOPIC`` names it. Both
cameras of the ``StreamSet`` then read that one topic (``StreamSet.side_by_side``); their
CameraInfo are the ``left``/``right`` ones nearest to it (raw ones for a raw frame), whose width
is the half frame's.
"""

from __future__ import annotations

import posixpath
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from tpi_logs.choices import MARKER_SOURCES
from tpi_logs.errors import LogError
from tpi_logs.logs.decode import is_mono, mono_problem
from tpi_logs.logs.read import TopicInfo
from tpi_logs.template import CAMERAS

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TRACKED = "tpi_msgs/msg/TrackedMarkers"
DEMO_INFO = "tpi_msgs/msg/DemoInfo"
WAYPOINTS = "tpi_msgs/msg/Waypoints"


class AmbiguousTopicsError(LogError):
    """Several image topics or stereo pairs fit equally: the message lists them and the flag
    (``--left``/``--right``) that chooses one. Every command that reads a log refuses it."""


IGNORED_PREFIXES: tuple[str, ...] = ("/tpi/ground_truth", "/tpi/plan")
"""Never read by ingest: ground truth is for tests and evaluation, plans are our own output."""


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
    encodings: dict[str, str | None] = field(default_factory=dict)  # per side, if probed
    calibration_files: tuple[str, ...] = ()  # the calibration comes from these, not CameraInfo

    @property
    def side_by_side(self) -> str | None:
        """The topic whose frames hold both cameras side by side (both cameras read it), if so."""
        left, right = (self.cameras.get(side, CameraStreams()).image for side in CAMERAS)
        return left if left is not None and left == right else None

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
        what = "markers and scene" if self.marker_source == "images" else "scene"
        for side, cam in self.cameras.items():
            if cam.image:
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
        if self.side_by_side:
            used[self.side_by_side] = (
                f"left and right images, each frame split in halves (left half: left camera; "
                f"{what})"
            )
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
    side_by_side: str | None = None  # one topic holding both cameras, left half the left one
    marker_source: str = "auto"
    calibration: tuple[str, ...] = ()  # calibration files (ROS YAML per camera, Kalibr camchain)

    def merged(self, other: Overrides) -> Overrides:
        """``other``'s explicit values over these (command line over config file)."""
        values = {k: v for k, v in vars(other).items() if v not in (None, "auto", ())}
        return replace(self, **values)


_WORD = r"(?<![A-Za-z0-9])({word})(?![A-Za-z0-9])"
_NUMBERED = re.compile(r"^(?P<stem>.*?[A-Za-z_])(?P<n>\d+)$")
_NOT_CAMERAS = frozenset({"depth", "disparity", "confidence", "disp", "points", "compresseddepth"})
"""Words of topics that are never cameras; ``compressedDepth`` is image_transport's depth plugin,
advertised beside every image (and left empty on a colour one)."""
_GREY_WORDS = frozenset({"gray", "grey", "mono"})


def side_of(name: str) -> str | None:
    """``left`` or ``right`` if exactly one of the two words is in the topic name."""
    words = set(re.split(r"[^a-z0-9]+", name.lower()))
    sides = [side for side in CAMERAS if side in words]
    return sides[0] if len(sides) == 1 else None


def _words(name: str) -> set[str]:
    return set(re.split(r"[^a-z0-9]+", name.lower()))


@dataclass(frozen=True)
class _Slot:
    """Where a topic sits in a stereo rig: the name with the camera blanked, and the camera."""

    key: str  # the topic with its camera part replaced by "{}"
    rank: int  # 0 left, 1 right for words; the camera number otherwise
    namespace: str  # the topic up to and including the camera part, e.g. /cam0


def _slots(name: str) -> list[_Slot]:
    """Every reading of ``name`` as one camera of a pair (a side word, or a numbered part)."""
    side = side_of(name)
    if side is not None:
        match = next(re.finditer(_WORD.format(word=side), name, flags=re.IGNORECASE))
        end = name.find("/", match.end())
        namespace = name if end < 0 else name[:end]
        key = name[: match.start()] + "{}" + name[match.end() :]
        return [_Slot(key, CAMERAS.index(side), namespace)]
    parts = name.split("/")
    out = []
    for i, part in enumerate(parts):
        found = _NUMBERED.match(part)
        if found:
            key = "/".join([*parts[:i], found["stem"] + "{}", *parts[i + 1 :]])
            out.append(_Slot(key, int(found["n"]), "/".join(parts[: i + 1])))
    return out


@dataclass(frozen=True)
class Pair:
    """A candidate stereo pair of image topics and the namespaces of its two cameras."""

    left: str
    right: str
    namespaces: tuple[str, str]

    def text(self) -> str:
        return f"{self.left} + {self.right}"


def stereo_pairs(images: list[TopicInfo]) -> list[Pair]:
    """Every pair of image topics whose names differ only in the camera (see the module)."""
    by_key: dict[str, dict[int, tuple[str, str]]] = {}
    for topic in images:
        if _words(topic.name) & _NOT_CAMERAS:
            continue
        for slot in _slots(topic.name):
            by_key.setdefault(slot.key, {})[slot.rank] = (topic.name, slot.namespace)
    pairs = []
    for cams in by_key.values():
        if len(cams) >= 2:
            (_, (left, ns_left)), (_, (right, ns_right)) = sorted(cams.items())[:2]
            pairs.append(Pair(left, right, (ns_left, ns_right)))
    return sorted(pairs, key=lambda p: p.text())


def discover(
    path: Path,
    topics: Mapping[str, TopicInfo],
    overrides: Overrides | None = None,
    *,
    probe: Callable[[str], str | None] | None = None,
) -> StreamSet:
    """The streams of one log; raises ``LogError`` for contradictory overrides or ambiguity.

    ``probe(topic)`` (optional) returns the encoding of a topic's first image
    (``decode.encoding_of``): it tells grey cameras from colour ones where names do not.
    """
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

    images = of_type(IMAGE, COMPRESSED)
    infos = of_type(CAMERA_INFO)
    calibrated_by_file = bool(ov.calibration)
    chosen = {side: named(getattr(ov, side), (IMAGE, COMPRESSED), f"--{side}") for side in CAMERAS}
    if chosen["left"] is not None and chosen["left"] == chosen["right"]:
        raise LogError(
            path,
            f"--left and --right both name {chosen['left']}: a stereo pair is two image topics, "
            f"one per camera{_side_by_side(chosen['left'])}",
        )
    split = named(ov.side_by_side, (IMAGE, COMPRESSED), "--side-by-side")
    if split is not None and (chosen["left"] or chosen["right"]):
        raise LogError(
            path,
            f"--side-by-side {split} and --left/--right both name the cameras' images: pass "
            "one or the other",
        )
    pairs = stereo_pairs(images)
    namespace: dict[str, str] = {}
    for pair in pairs:
        namespace.setdefault(pair.left, pair.namespaces[0])
        namespace.setdefault(pair.right, pair.namespaces[1])
    encodings: dict[str, str | None] = {}

    def encoding(topic: str) -> str | None:
        if topic not in encodings:
            encodings[topic] = probe(topic) if probe is not None else None
        return encodings[topic]

    def info_of(image: str | None) -> str | None:
        return _pick_info(image, namespace.get(image or ""), infos)

    if split is None and (chosen["left"] is None or chosen["right"] is None):
        given = chosen["left"] or chosen["right"]
        fitting = [p for p in pairs if given in (None, p.left, p.right)]
        if fitting:
            pair = _best_pair(path, fitting, info_of, encoding, calibrated_by_file)
            chosen = {"left": chosen["left"] or pair.left, "right": chosen["right"] or pair.right}
        elif given is None:
            split = _pick_side_by_side(path, images)
            if split is None:
                chosen = {side: _pick_image(path, side, images) for side in CAMERAS}
    if split is not None:
        chosen = {side: split for side in CAMERAS}
    cameras: dict[str, CameraStreams] = {}
    for side in CAMERAS:
        image = chosen[side]
        info = named(getattr(ov, f"{side}_info"), (CAMERA_INFO,), f"{side}_info")
        if info is None and not calibrated_by_file:
            if split is not None:
                info = _side_by_side_info(side, split, infos)
            else:
                info = info_of(image) if image in namespace else _pick_near(side, image, infos)
        markers = named(getattr(ov, f"{side}_markers"), (TRACKED,), f"{side}_markers")
        markers = markers or _pick_near(side, image, of_type(TRACKED))
        cameras[side] = CameraStreams(image=image, info=info, markers=markers)
    if split is None and not calibrated_by_file:
        cameras = _infos_by_name(cameras, infos)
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
        encodings={s: encoding(c.image) if c.image else None for s, c in cameras.items()},
        calibration_files=tuple(ov.calibration),
    )


def _grey(topic: str, encoding: str | None) -> bool:
    if encoding is not None:
        return is_mono(encoding)
    return bool(_words(topic) & _GREY_WORDS)


def _best_pair(
    path: Path,
    pairs: list[Pair],
    info_of: Callable[[str | None], str | None],
    encoding: Callable[[str], str | None],
    calibrated_by_file: bool,
) -> Pair:
    """The preferred pair (see the module docstring); ties are a ``LogError`` naming them."""

    def infos(pair: Pair) -> tuple[str | None, str | None]:
        return info_of(pair.left), info_of(pair.right)

    def rectified(pair: Pair) -> bool:
        return all("rect" in t.lower() for t in (pair.left, pair.right))

    # the CameraInfo topics that a raw pair has too: they calibrate its raw frames (image_proc
    # publishes image_rect* beside image_raw and the camera's one camera_info)
    raw_infos = {infos(p) for p in pairs if not rectified(p) and None not in infos(p)}

    def rank(pair: Pair) -> tuple[int, ...]:
        calibrated = calibrated_by_file or all(info_of(t) for t in (pair.left, pair.right))
        msgtypes_raw = all("compressed" not in t.split("/")[-1] for t in (pair.left, pair.right))
        if not rectified(pair):
            frames = 1
        else:  # rectified by its own CameraInfo (a ZED's), or by the raw camera's (image_proc)
            frames = 2 if not calibrated_by_file and infos(pair) in raw_infos else 0
        return (
            0 if calibrated else 1,
            1 if any(_grey(t, encoding(t)) for t in (pair.left, pair.right)) else 0,
            frames,
            0 if msgtypes_raw else 1,
            0 if all("image_raw" in t for t in (pair.left, pair.right)) else 1,
        )

    ranked = sorted(pairs, key=lambda p: (rank(p), p.text()))
    best = [p for p in ranked if rank(p) == rank(ranked[0])]
    if len(best) > 1:
        listed = "; ".join(p.text() for p in best)
        raise AmbiguousTopicsError(
            path,
            f"{len(best)} stereo pairs fit equally ({listed}); choose one with "
            f"--left {best[0].left} --right {best[0].right} (or [topics] in --config)",
        )
    return best[0]


def _pick_image(path: Path, side: str, images: list[TopicInfo]) -> str | None:
    """The image topic of ``side`` when no pair shares one name: ``Image``, ``raw`` first."""
    mine = [t for t in images if side_of(t.name) == side and not _words(t.name) & _NOT_CAMERAS]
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
        raise AmbiguousTopicsError(
            path,
            f"several {side} image topics ({best.name}, {', '.join(ties)}); name one with --{side}",
        )
    return best.name


def _infos_by_name(
    cameras: dict[str, CameraStreams], infos: list[TopicInfo]
) -> dict[str, CameraStreams]:
    """Both cameras' CameraInfo when neither sits in its image's namespace but the log's
    CameraInfo topics under the images' common namespace make exactly one pair by name
    (``/camera_info_left`` and ``/camera_info_right`` beside ``/image_left`` and
    ``/image_right``; never another rig's, e.g. ``/rear/...`` for ``/front/...`` images)."""
    images = [c.image for c in cameras.values()]
    if any(c.info for c in cameras.values()) or None in images:
        return cameras
    common = posixpath.commonpath([str(i) for i in images]).rstrip("/") + "/"
    pairs = stereo_pairs([t for t in infos if t.name.startswith(common)])
    if len(pairs) != 1:
        return cameras
    found = {"left": pairs[0].left, "right": pairs[0].right}
    return {side: replace(c, info=found[side]) for side, c in cameras.items()}


def _pick_info(image: str | None, namespace: str | None, infos: list[TopicInfo]) -> str | None:
    """The CameraInfo of the camera ``namespace`` (e.g. ``/cam0``) nearest to the image topic."""
    if image is None or namespace is None:
        return None
    inside = [t.name for t in infos if t.name.startswith(namespace.rstrip("/") + "/")]
    if not inside:
        # the camera's own namespace has none: a sibling like /zed/left_raw -> /zed/left
        stem = namespace.rsplit("/", 1)[0]
        last = namespace.rsplit("/", 1)[-1]
        inside = [
            t.name
            for t in infos
            if t.name.startswith(stem + "/")
            and last.startswith(t.name[len(stem) + 1 :].split("/")[0])
        ]
    if not inside:
        return None
    return max(inside, key=lambda n: (_shared_depth(n, image), n == namespace + "/camera_info"))


def _shared_depth(a: str, b: str) -> int:
    depth = 0
    for x, y in zip(a.strip("/").split("/"), b.strip("/").split("/"), strict=False):
        if x != y:
            break
        depth += 1
    return depth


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
                raise LogError(
                    path,
                    f"no stereo pair: only the {other} camera ({have}); name the {side} "
                    f"one with --{side} TOPIC",
                )
            raise LogError(path, f"no stereo cameras found{_wrong_types(topics)}")
        if cams[side].info is None and not streams.calibration_files:
            raise LogError(
                path,
                f"missing calibration: no CameraInfo for the {side} camera ({need}); pass "
                "--calibration FILE (ROS camera_calibration YAML per camera, or a Kalibr camchain)",
            )
    if source == "images":
        for side in CAMERAS:
            encoding = streams.encodings.get(side)
            if encoding is not None and is_mono(encoding):
                raise LogError(path, mono_problem(str(cams[side].image), encoding))


SIDE_BY_SIDE_NAMES = frozenset({"stereo", "sbs", "side_by_side", "stereo_raw"})
"""Camera-level names of a topic that holds both cameras side by side in one frame."""
_TRANSPORTS = frozenset({"compressed", "theora", "ffmpeg", "h264"})


def is_side_by_side(topic: str) -> bool:
    """Whether a topic's camera-level name (the last or second-to-last part, after an
    image_transport suffix) says it holds both cameras in one frame (``SIDE_BY_SIDE_NAMES``)."""
    parts = [p for p in topic.lower().split("/") if p]
    while len(parts) > 1 and parts[-1] in _TRANSPORTS:
        parts.pop()
    return bool(set(parts[-2:]) & SIDE_BY_SIDE_NAMES) and not _words(topic) & _NOT_CAMERAS


def _pick_side_by_side(path: Path, images: list[TopicInfo]) -> str | None:
    """The side-by-side topic of a log without a left/right pair: rectified over raw,
    ``Image`` over ``CompressedImage``; a tie is an ``AmbiguousTopicsError``."""
    found = [t for t in images if is_side_by_side(t.name)]
    if not found:
        return None

    def rank(t: TopicInfo) -> tuple[int, int]:
        return ("rect" not in t.name.lower(), t.msgtype != IMAGE)

    found.sort(key=lambda t: (rank(t), t.name))
    ties = [t.name for t in found if rank(t) == rank(found[0])]
    if len(ties) > 1:
        raise AmbiguousTopicsError(
            path,
            f"{len(ties)} side-by-side image topics fit equally ({', '.join(ties)}); choose one "
            f"with --side-by-side {ties[0]} (or [topics] side_by_side in --config)",
        )
    return found[0].name


def _side_by_side_info(side: str, topic: str, infos: list[TopicInfo]) -> str | None:
    """The CameraInfo of ``side`` for a side-by-side ``topic``: a ``side`` topic sharing the
    deepest namespace with it, raw (``left_raw/camera_info``) for a raw frame, else not."""
    raw = "raw" in topic.lower()
    mine = [t.name for t in infos if side_of(t.name) == side]
    if not mine:
        return None
    return min(mine, key=lambda n: (-_shared_depth(n, topic), ("raw" in n.lower()) != raw, n))


def _side_by_side(topic: str) -> str:
    """A hint for ``--left`` and ``--right`` naming one side-by-side topic."""
    if is_side_by_side(topic):
        return (
            "; it looks like a side-by-side frame of both cameras: split it with "
            f"--side-by-side {topic}"
        )
    return ""


def _wrong_types(topics: Mapping[str, TopicInfo]) -> str:
    """A hint naming the image topics that make no pair, or camera-like topics of other types."""
    images = sorted(
        n
        for n, t in topics.items()
        if t.msgtype in (IMAGE, COMPRESSED) and not n.startswith(IGNORED_PREFIXES)
    )
    if images:
        return (
            f" among the image topics ({', '.join(images)}): name the pair with "
            "--left TOPIC --right TOPIC"
        )
    odd = [
        f"{t.name} is {t.msgtype}"
        for t in topics.values()
        if side_of(t.name) and "image" in t.name and t.msgtype not in (IMAGE, COMPRESSED)
    ]
    return f" ({'; '.join(odd)})" if odd else " (no Image or CompressedImage topics)"
