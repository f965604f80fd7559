"""The one streaming pass over a log: pair stereo frames, find the markers, keep the rest scene.

Only what a template needs survives a frame: the marker positions (a few numbers) and, until the
hand starts to move, a running sum of the frames (the scene at rest, averaged to lower the
sensor noise SIFT sees). Raw messages are hashed as they pass, so nothing is held twice.

The reading thread reads and deserialises; decoding a pair's images, hashing them and finding
their markers run on ``LOOKERS`` threads beside it (OpenCV, hashlib and the compiled marker
kernel release the GIL), a few pairs ahead at most, their results taken back in log order.

A side-by-side topic (``StreamSet.side_by_side``) is one message per stereo pair: it is
decoded and hashed once, its left half is the left camera's frame and its right half the
right camera's, both at its stamp.

Frames are paired and timed by their header stamps. A camera whose header stamps are zero, or
do not increase (constant, repeated or going backwards: a driver that never sets them, a clock
reset), cannot be paired or timed by them: the pass starts again on the log times, with a
warning, rather than build a template of zero duration or mismatched pairs. So it does when no
left stamp comes near a right one (two cameras on clocks of their own).
"""

from __future__ import annotations

import hashlib
import os
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tpi_logs.errors import LogError
from tpi_logs.ingest.calibration import check_baseline, normalised
from tpi_logs.ingest.discover import CAMERA_INFO, DEMO_INFO, TRACKED, WAYPOINTS, StreamSet
from tpi_logs.ingest.notes import Note
from tpi_logs.ingest.pairing import StampPairer
from tpi_logs.logs import decode
from tpi_logs.logs.compressed import MAX_IMAGE_SIZE
from tpi_logs.logs.read import LogReader, Message
from tpi_logs.logs.schemas import typestore
from tpi_logs.template import CAMERAS, Calibration, Labels, StereoCalibration, hand_index
from tpi_logs.vision.markers import DEFAULT_MARKER_CLASSES, ColourClass, detect_markers, kernel_pays
from tpi_logs.vision.units import scaled_px

LOOKERS = min(2, os.cpu_count() or 1)
"""Threads that decode, hash and search frames beside the reading thread (0: all in one)."""
_AHEAD = 6  # stereo pairs in flight at most: memory stays flat on any log
_STAMPED = 12
"""Bytes of a serialised message up to the end of its header stamp (CDR: the encapsulation and
the stamp; ROS 1: seq and the stamp): a CameraInfo whose bytes after them equal the first's is
the first's calibration, not decoded again."""


@dataclass(frozen=True)
class StreamOptions:
    """How the pass reads frames: pairing tolerance, colour classes, the rest-scene rule."""

    tolerance_ns: int | None = None  # None: a fraction of the measured frame period (pairing.py)
    classes: tuple[ColourClass, ...] = DEFAULT_MARKER_CLASSES
    onset_px: float = 2.0  # reference px (vision.units) the hand moves when the motion starts
    max_rest_frames: int = 10  # frames averaged into the scene at rest
    max_image_size: tuple[int, int] = MAX_IMAGE_SIZE  # (width, height) px; larger is refused

    @property
    def marker_names(self) -> tuple[str, ...]:
        """Marker names in the order of ``classes``."""
        return tuple(c.name for c in self.classes)

    @property
    def hand(self) -> int:
        """Index of the path marker: ``hand``, else the last (most distal) class."""
        return hand_index(self.marker_names)


@dataclass
class Observations:
    """What one pass collected: per-frame marker pixels, the rest scene, calibration, labels."""

    path: Path
    stamps: np.ndarray  # (p,) int64 ns, left header stamps of the stereo pairs
    markers: dict[str, np.ndarray]  # per camera (p, m, 2) px, NaN where not found
    rectified: bool  # markers are already undistorted, rectified px (an external tracker said so)
    rest_images: dict[str, np.ndarray]  # per camera (H, W, 3) uint8, mean of the rest frames
    rest_frames: int  # frames averaged into ``rest_images`` (0 without images)
    calibration: StereoCalibration
    kind: str  # DemoInfo kind, "" if the log has none
    labels: Labels | None  # None if the log has no DemoInfo
    waypoints: Any | None  # the decoded /tpi/waypoints message, if any
    unpaired: dict[str, int]
    content_hash: str
    t_start: int  # ns log time of the first message used
    t_end: int
    tolerance_ns: int  # the pairing tolerance used (given, or from the frame period)
    period_ns: int | None  # the frame period measured for the tolerance (None if given)
    clock: str = "header"  # "header" stamps, or "log" time where the header stamps are unusable
    notes: list[Note] = field(default_factory=list)  # e.g. why the log time was used


@dataclass
class _Rest:
    """Running mean of the stereo frames until the hand leaves its first position."""

    options: StreamOptions
    sums: dict[str, np.ndarray] = field(default_factory=dict)
    first: dict[str, np.ndarray] = field(default_factory=dict)
    count: int = 0
    done: bool = False

    def add(self, images: dict[str, np.ndarray], hand: dict[str, np.ndarray] | None) -> None:
        if self.done:
            return
        if hand is not None and self.count:
            moved = [np.linalg.norm(hand[c] - self.first[c]) for c in CAMERAS]
            h, w = images[CAMERAS[0]].shape[:2]
            if not all(np.isfinite(moved)) or max(moved) > scaled_px(self.options.onset_px, w, h):
                self.done = True
                return
        if not self.count:
            self.first = dict(hand) if hand is not None else {}
            self.sums = {c: images[c].astype(np.float64) for c in CAMERAS}
        else:
            for c in CAMERAS:
                self.sums[c] += images[c]
        self.count += 1
        self.done = self.count >= self.options.max_rest_frames or (
            hand is not None and not all(np.isfinite(hand[c]).all() for c in CAMERAS)
        )

    def images(self) -> dict[str, np.ndarray]:
        return {c: np.rint(s / self.count).astype(np.uint8) for c, s in self.sums.items()}


class _HeaderStampsError(Exception):
    """One camera's header stamps cannot pair or time its frames: use the log time instead."""

    def __init__(self, topic: str, why: str, observations: Observations | None = None) -> None:
        super().__init__(f"{topic}: header stamps {why}")
        self.topic, self.why = topic, why
        self.observations = observations  # what the header stamps gave, if anything


_Looked = tuple[dict[str, "np.ndarray | LogError"], dict[str, np.ndarray], list[bytes]]
"""What a looker found in a pair: images (or why not), markers per camera, message digests."""


class _Pass:
    """State of one pass; ``feed`` takes each message of the log once, in log order."""

    def __init__(
        self,
        reader: LogReader,
        streams: StreamSet,
        options: StreamOptions,
        clock: str,
        calibration: StereoCalibration | None = None,
        compiled: bool = True,
    ) -> None:
        self.reader, self.streams, self.options = reader, streams, options
        self.compiled = compiled  # markers by the compiled kernel, else by its numpy twin
        self.clock = clock  # "header" or "log"
        self.last: dict[str, int] = {}  # per topic, the stamp of its latest frame
        self.path = reader.path
        self.tracking = streams.marker_source == "tracker"
        self.split = streams.side_by_side  # the topic holding both cameras' frames, if any
        self.by_topic: dict[str, tuple[str, str]] = {}
        for side, cam in streams.cameras.items():
            if cam.image:
                self.by_topic[cam.image] = ("split" if self.split else "image", side)
            if cam.info:
                self.by_topic[cam.info] = ("info", side)
            if cam.markers and self.tracking:
                self.by_topic[cam.markers] = ("tracker", side)
        self.images: StampPairer[Any] = StampPairer(tolerance=options.tolerance_ns)
        self.tracker: StampPairer[Any] = StampPairer(tolerance=options.tolerance_ns)
        self.pairer = self.tracker if self.tracking else self.images  # the one that times frames
        self.rest = _Rest(options)
        self.calibration: dict[str, Calibration] = calibration.cameras if calibration else {}
        self.bad_info: dict[str, LogError] = {}
        self.sizes: dict[str, tuple[int, int]] = {}  # per camera, (width, height) of its frames
        self.first_info: dict[str, Calibration] = {}  # per camera, its first valid CameraInfo
        self.first_raw: dict[str, bytes] = {}  # and its bytes after the header stamp
        self.stamps: list[int] = []
        self.markers: dict[str, list[np.ndarray]] = {c: [] for c in CAMERAS}
        self.rectified: set[bool] = set()
        self.kind = ""
        self.labels: Labels | None = None
        self.waypoints: Any | None = None
        self.digests: list[bytes] = []  # one per message used; sorted, they make the hash
        self.cdr = reader.format.encoding == "cdr"
        self.t_range: list[int] = []
        self.pool = ThreadPoolExecutor(LOOKERS) if LOOKERS and not self.tracking else None
        self.ahead: deque[tuple[int, tuple[tuple[Message, Any], ...], dict, Future]] = deque()

    def close(self) -> None:
        """Stop the looker threads (pending work is dropped)."""
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)

    def use(self, message: Message, digest: bytes | None = None) -> None:
        """Hash a message that goes into the template (topic name and its CDR bytes).

        ROS 1 messages are hashed in their CDR form (decoded and re-serialised, which is
        lossless for the contract's types), and the content hash is taken over the sorted
        per-message digests (formats order messages of equal stamps differently), so one
        demonstration has one identity in every format. ``digest`` is ``_digest``'s, if taken.
        """
        self.digests.append(digest or _digest(message.topic, self._cdr(message)))
        if not self.t_range:
            self.t_range = [message.stamp_ns, message.stamp_ns]
        self.t_range[0] = min(self.t_range[0], message.stamp_ns)
        self.t_range[1] = max(self.t_range[1], message.stamp_ns)

    def _cdr(self, message: Message) -> bytes:
        if self.cdr:
            return message.raw
        return typestore().serialize_cdr(self.reader.decode(message), message.msgtype)

    def _stamp(self, message: Message, msg: Any) -> int:
        """The frame's stamp on this pass's clock; each camera's must increase."""
        topic = message.topic
        stamp = decode.stamp_ns(msg) if self.clock == "header" else message.stamp_ns
        last = self.last.get(topic)
        why = ""
        if stamp <= 0:
            why = "are zero" if stamp == 0 else "are negative"
        elif last is not None and stamp == last:
            why = f"repeat ({stamp} ns twice in a row)"
        elif last is not None and stamp < last:
            why = f"go backwards ({last} ns, then {stamp} ns)"
        if why and self.clock == "header":
            raise _HeaderStampsError(topic, why)
        if why:
            problem = f"neither header stamps nor log times increase (log times {why})"
            raise LogError(self.path, f"{topic}: {problem}")
        self.last[topic] = stamp
        return stamp

    def feed(self, message: Message) -> None:
        topic = message.topic
        if message.msgtype == DEMO_INFO and topic == self.streams.demo_info:
            self.use(message)
            self.kind, self.labels = decode.labels(self.reader.decode(message))
            return
        if message.msgtype == WAYPOINTS and topic == self.streams.waypoints:
            self.use(message)
            self.waypoints = self.reader.decode(message)
            return
        what, side = self.by_topic[topic]
        where = f"{self.path}: {topic}"
        if what == "info":
            if message.msgtype != CAMERA_INFO:
                raise LogError(self.path, f"{topic} carries {message.msgtype}, not CameraInfo")
            if side in self.first_info:
                if message.raw[_STAMPED:] != self.first_raw[side]:  # else the same calibration
                    self._same_calibration(side, message, where)
                return
            try:
                self.first_info[side] = decode.calibration(self.reader.decode(message), where)
                self.first_raw[side] = message.raw[_STAMPED:]
            except LogError as exc:  # named by the log, so a failed ingest says which topic
                self.bad_info.setdefault(side, LogError(self.path, f"{topic}: {exc.problem}"))
                return
            self.calibration.setdefault(side, self.first_info[side])
            self.use(message)
            if len(self.calibration) == len(CAMERAS):  # name a bad baseline before the pass
                self.calibration = normalised(StereoCalibration(**self.calibration)).cameras
                check_baseline(self.path, StereoCalibration(**self.calibration))
            return
        if what == "tracker":
            if message.msgtype != TRACKED:
                raise LogError(self.path, f"{topic} carries {message.msgtype}, not TrackedMarkers")
            msg = self.reader.decode(message)
            pairs = self.tracker.push(side, self._stamp(message, msg), (message, msg))
            for stamp, left, right in pairs:
                self._tracked(stamp, left, right)
            return
        if self.tracking and self.rest.done:
            return  # the tracker gives the path, the first stereo pair gives the scene
        msg = self.reader.decode(message)
        stamp = self._stamp(message, msg)
        for camera in CAMERAS if what == "split" else (side,):  # a split frame: both at once
            for at, left, right in self.images.push(camera, stamp, (message, msg)):
                self._frame(at, left, right)

    def _messages(self, pair: tuple[tuple[Message, Any], ...]) -> tuple[tuple[Message, Any], ...]:
        """The distinct messages of a pair: one for a side-by-side frame, else both."""
        return pair[:1] if self.split else pair

    def _same_calibration(self, side: str, message: Message, where: str) -> None:
        """Refuse a CameraInfo that differs from the camera's first: a template has one.

        Logs carry no checksum of their own (ROS bags) or may be damaged before a CRC was taken,
        so a calibration that changes mid-log is taken for what it most likely is, damage (or
        a re-calibration the template could not follow), and never silently ignored.
        """
        at = f"{where} at {message.stamp_ns / 1e9:.3f} s"
        first = self.first_info[side]
        try:
            again = decode.calibration(self.reader.decode(message), at)
        except LogError as exc:
            raise LogError(
                self.path, f"{message.topic}: CameraInfo changes mid-log ({exc.problem})"
            ) from None
        changed = [
            name
            for name in ("K", "D", "R", "P")
            if not np.array_equal(getattr(first, name), getattr(again, name))
        ]
        if (first.width, first.height) != (again.width, again.height):
            changed.append("image size")
        if first.distortion_model != again.distortion_model:
            changed.append("distortion model")
        if changed:
            raise LogError(
                self.path,
                f"{message.topic}: CameraInfo changes mid-log ({', '.join(changed)} at "
                f"{message.stamp_ns / 1e9:.3f} s differ from the first; a template holds one "
                "calibration, so the log is damaged or was re-calibrated while recording)",
            )

    def _tracked(self, stamp: int, *pair: tuple[Message, Any]) -> None:
        names = self.options.marker_names
        for cam, (message, msg) in zip(CAMERAS, pair, strict=True):
            self.use(message)
            pixels, rectified = decode.tracked_markers(msg, names, f"{self.path}: {message.topic}")
            self.markers[cam].append(pixels)
            self.rectified.add(rectified)
        self.stamps.append(stamp)

    def _frame(self, stamp: int, *pair: tuple[Message, Any]) -> None:
        if not self.tracking:  # colour markers: a grey camera is refused before any work
            for message, msg in self._messages(pair):
                encoding = decode.encoding_of(msg)
                if decode.is_mono(encoding):
                    raise LogError(self.path, decode.mono_problem(message.topic, encoding))
        calibration = {cam: self.calibration.get(cam) for cam in CAMERAS}
        if self.tracking:
            images = self._checked(pair, calibration, self._look(pair, [])[0])
            self.rest.add(images, None)
            self.rest.done = True
            for message, _ in self._messages(pair):
                self.use(message)
            return
        raws = [(message.topic, self._cdr(message)) for message, _ in self._messages(pair)]
        if self.pool is None:
            self._take(stamp, pair, calibration, self._look(pair, raws))
            return
        looked = self.pool.submit(self._look, pair, raws)
        self.ahead.append((stamp, pair, calibration, looked))
        while self.ahead and (len(self.ahead) > _AHEAD or self.ahead[0][-1].done()):
            self._take_next()

    def _take_next(self) -> None:
        stamp, pair, calibration, looked = self.ahead.popleft()
        self._take(stamp, pair, calibration, looked.result())

    def _look(
        self, pair: tuple[tuple[Message, Any], ...], raws: list[tuple[str, bytes]]
    ) -> _Looked:
        """A pair's images (or why one cannot be decoded), markers and digests: the work that
        runs on the looker threads. Nothing of the pass changes here (``_take`` does that)."""
        images: dict[str, np.ndarray | LogError] = {}
        if self.split:
            message, msg = pair[0]
            try:
                rgb = decode.image_rgb(msg, _at(message), self.options.max_image_size)
                halves = decode.split_side_by_side(rgb, _at(message))
                images.update(zip(CAMERAS, halves, strict=True))
            except LogError as exc:
                images = dict.fromkeys(CAMERAS, LogError(self.path, str(exc)))
        for cam, (message, msg) in zip(CAMERAS, pair, strict=True):
            if cam in images:
                continue
            try:
                images[cam] = decode.image_rgb(msg, _at(message), self.options.max_image_size)
            except LogError as exc:  # named by the log, so a failed ingest says which frame
                images[cam] = LogError(self.path, str(exc))
        if self.tracking or any(isinstance(i, LogError) for i in images.values()):
            return images, {}, []
        classes, compiled = self.options.classes, self.compiled
        found = {cam: detect_markers(images[cam], classes, compiled=compiled) for cam in CAMERAS}
        return images, found, [_digest(topic, raw) for topic, raw in raws]

    def _checked(
        self,
        pair: tuple[tuple[Message, Any], ...],
        calibration: dict[str, Calibration | None],
        images: dict[str, np.ndarray | LogError],
    ) -> dict[str, np.ndarray]:
        """The pair's images once each is decoded, as large as the camera's earlier frames and
        its CameraInfo (as known when the pair was read), camera by camera; else the LogError."""
        for cam, (message, _) in zip(CAMERAS, pair, strict=True):
            image = images[cam]
            if isinstance(image, LogError):
                raise image
            h, w = image.shape[:2]
            if self.sizes.setdefault(cam, (w, h)) != (w, h):
                first = self.sizes[cam]
                raise LogError(
                    self.path,
                    f"{_at(message)}: a {w}x{h} frame where earlier frames are "
                    f"{first[0]}x{first[1]}",
                )
            cal = calibration[cam]
            if cal is not None and (h, w) != (cal.height, cal.width):
                what = f"{cam} halves of side-by-side frames are" if self.split else "images but"
                raise LogError(
                    self.path,
                    f"{message.topic}: {w}x{h} {what} CameraInfo says {cal.width}x{cal.height}",
                )
        return images  # type: ignore[return-value]  # every one checked above

    def _take(
        self,
        stamp: int,
        pair: tuple[tuple[Message, Any], ...],
        calibration: dict[str, Calibration | None],
        looked: _Looked,
    ) -> None:
        """Fold one looked-at pair into the pass, in log order."""
        images, found, digests = looked
        images = self._checked(pair, calibration, images)
        self.rest.add(images, {cam: found[cam][self.options.hand] for cam in CAMERAS})
        for (message, _), digest in zip(self._messages(pair), digests, strict=True):
            self.use(message, digest)
        for cam in CAMERAS:
            self.markers[cam].append(found[cam])
        self.stamps.append(stamp)
        self.rectified.add(False)

    def result(self, *, end: bool = True) -> Observations:
        """The pass's observations; ``end`` False when the reading stopped before the log's end
        (frames still waiting for a partner are then not counted as unpaired)."""
        for stamp, left, right in self.images.finish(end=end):
            if not (self.tracking and self.rest.done):
                self._frame(stamp, left, right)
        while self.ahead:
            self._take_next()
        for stamp, left, right in self.tracker.finish(end=end):
            self._tracked(stamp, left, right)
        for side in CAMERAS:
            if side not in self.calibration:
                raise self.bad_info.get(side) or LogError(
                    self.path, f"missing calibration: no CameraInfo message for the {side} camera"
                )
            cal, size = self.calibration[side], self.sizes.get(side)
            if size is not None and size != (cal.width, cal.height):
                raise LogError(
                    self.path,
                    f"{side} frames are {size[0]}x{size[1]} but CameraInfo says "
                    f"{cal.width}x{cal.height}",
                )
        stereo = normalised(StereoCalibration(**self.calibration))
        check_baseline(self.path, stereo)
        unpaired = self.pairer.unpaired
        tolerance = self.pairer.tolerance or 0
        left = self.streams.cameras["left"]
        topic = (left.markers if self.tracking else left.image) or "left"
        if not self.stamps and self.clock == "header" and all(unpaired.values()):
            raise _HeaderStampsError(topic, "never come within the tolerance of the right's")
        if not self.stamps:
            raise LogError(
                self.path,
                f"no stereo frame pairs within {tolerance / 1e6:g} ms "
                f"({unpaired['left']} left and {unpaired['right']} right frames unpaired"
                f"{_offset_hint(self.pairer)})",
            )
        if len(self.rectified) > 1:
            raise LogError(self.path, "tracker mixes raw and rectified marker pixels")
        m = len(self.options.classes)
        observations = Observations(
            path=self.path,
            stamps=np.asarray(self.stamps, dtype=np.int64),
            markers={
                c: np.asarray(v, dtype=np.float64).reshape(-1, m, 2)
                for c, v in self.markers.items()
            },
            rectified=self.rectified == {True},
            rest_images=self.rest.images() if self.rest.count else {},
            rest_frames=self.rest.count,
            calibration=stereo,
            kind=self.kind,
            labels=self.labels,
            waypoints=self.waypoints,
            unpaired=dict(unpaired),
            content_hash=hashlib.sha256(b"".join(sorted(self.digests))).hexdigest(),
            t_start=self.t_range[0],
            t_end=self.t_range[1],
            tolerance_ns=tolerance,
            period_ns=self.pairer.period,
            clock=self.clock,
        )
        observations.notes += _rectified_by_name(self.streams, stereo)
        if self.clock == "header" and min(unpaired.values()) > len(self.stamps):
            why = "leave more frames of both cameras unpaired than they pair"
            raise _HeaderStampsError(topic, why, observations)  # the log time may do better
        return observations


def observe(
    reader: LogReader,
    streams: StreamSet,
    options: StreamOptions | None = None,
    *,
    progress: Callable[[int], None] | None = None,
    max_pairs: int | None = None,
    calibration: StereoCalibration | None = None,
    compiled: bool | None = None,
) -> Observations:
    """Stream the log once and collect its ``Observations``; ``progress(n)`` after n messages.

    If a camera's header stamps are unusable (module docstring), the log is streamed a second
    time on its log times and the observations carry a note saying so. Where the header stamps
    pair some frames but leave most of both cameras' unpaired, the log time is tried too and
    kept only if it pairs more. ``max_pairs`` stops after that many stereo pairs (``info``'s
    look at the first frames). ``calibration`` (from files) replaces the log's CameraInfo.
    ``compiled`` chooses the marker kernel (True) or its numpy twin (False), which find the
    same positions; None: the twin for a log of at most ``vision.markers.TWIN_FRAMES`` image
    frames (or ``max_pairs`` pairs) unless the kernel is loaded already.
    """
    options = options or StreamOptions()
    if compiled is None:
        frames = sum(reader.topics[c.image].count for c in streams.cameras.values() if c.image)
        if max_pairs is not None:
            frames = min(frames, 2 * max_pairs)
        compiled = kernel_pays(frames)
    try:
        run = _Pass(reader, streams, options, "header", calibration, compiled)
        return _observe(run, progress, max_pairs)
    except _HeaderStampsError as bad:
        why, by_header = str(bad), bad.observations
    try:
        run = _Pass(reader, streams, options, "log", calibration, compiled)
        observations = _observe(run, progress, max_pairs)
    except LogError:
        if by_header is None:
            raise
        return by_header
    if by_header is not None and len(observations.stamps) <= len(by_header.stamps):
        return by_header
    observations.notes.append(
        Note(
            "header stamps unusable: frames timed by log time",
            f"{why}: frames paired and timed by their log time instead",
            None,
        )
    )
    return observations


def _observe(
    run: _Pass, progress: Callable[[int], None] | None, max_pairs: int | None
) -> Observations:
    try:
        end = True
        for n, message in enumerate(run.reader.messages(run.streams.topics()), start=1):
            run.feed(message)
            if progress is not None and n % 16 == 0:
                progress(n)
            if max_pairs is not None and len(run.stamps) + len(run.ahead) >= max_pairs:
                end = False
                break
        return run.result(end=end)
    finally:
        run.close()


def _rectified_by_name(streams: StreamSet, stereo: StereoCalibration) -> list[Note]:
    """A warning when both image topics are named rectified (``image_rect_color``) but their
    CameraInfo describes a lens (distortion, or a rectification R): by ROS's convention it then
    calibrates raw frames (image_proc's output recorded without ``image_raw``), and the markers
    of these frames are undistorted and rectified as if they were raw."""
    images = [streams.cameras[c].image or "" for c in CAMERAS]
    if streams.calibration_files or streams.side_by_side or streams.marker_source != "images":
        return []
    if not all("rect" in image.lower() for image in images):
        return []
    lens = [np.any(c.D != 0) or not np.allclose(c.R, np.eye(3)) for c in stereo.cameras.values()]
    if not any(lens):
        return []
    return [
        Note(
            "rectified frames with a raw camera's CameraInfo",
            f"{images[0]} and {images[1]} are named rectified, but their CameraInfo has lens "
            "distortion: it calibrates raw frames, so the markers are undistorted as if these "
            "were raw; record the raw frames (image_raw) beside them",
            None,
        )
    ]


def _offset_hint(pairer: StampPairer[Any]) -> str:
    """What the cameras' offset says of a log where no frame paired: how far apart they are and
    the ``--pair-tolerance-ms`` that pairs them (below half a frame period), if one does."""
    offset = pairer.offset()
    if not offset:
        return ""
    first, second = ("right", "left") if offset > 0 else ("left", "right")
    ms = abs(offset) / 1e6
    hint = f"; the {first} camera's frames come {ms:.0f} ms after the {second}'s"
    need = int(np.ceil(ms)) + 1  # a millisecond to spare for the stamps' jitter
    if pairer.period is None or need < pairer.period / 2e6:
        return f"{hint}: cameras not synchronised? pass --pair-tolerance-ms {need}"
    return f"{hint}, half a frame period: the cameras are not synchronised"


def _at(message: Message) -> str:
    return f"{message.topic}, frame at {message.stamp_ns / 1e9:.3f} s"


def _digest(topic: str, cdr: bytes) -> bytes:
    """One message's digest: sha256 of its topic, a NUL and its CDR bytes."""
    digest = hashlib.sha256(topic.encode() + b"\0")
    digest.update(cdr)
    return digest.digest()
