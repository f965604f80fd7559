"""Foreign logs: the sample logs rewritten the way real camera drivers and tools write them.

Nothing here uses tpi-logs' own reader or writer. A sample log is read with mcap's reader and
decoded with rosbags' typestore; the rewritten log is written with mcap's writer (``.mcap``, CDR
from rosbags' serializer, or ROS 1 bytes for ``mcap-ros1``) or with rosbags' own bag writers
(``ros2`` sqlite3, ``ros2-mcap``, ``ros1``). ``Rig`` says how: topic names, image encoding,
extra topics of a record-all bag, image scale, how CameraInfo is published, the
baseline. The pixels stay those of the source log (a JPEG decoded once) unless the rig asks for
a larger image (``scale``: nearest-neighbour blocks, exact). Rigs the committed sample cannot
show (another frame rate, a fisheye lens) are rendered natively by the sample world first
(``make_demonstration(rate_hz=..., lens=...)``) and that log is rewritten.

Typical use::

    source = sample_records(SAMPLES / "exp1_subj01.mcap")
    path = build(tmp / "zed.mcap", source, ZED)           # or write_log(path, records, fmt, store)
"""

from __future__ import annotations

import copy
import dataclasses
import functools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from rosbags.rosbag1 import Reader as Bag1Reader
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Bag2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"
IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
SIDES = ("left", "right")
GROUND_TRUTH = "/tpi/ground_truth"


@dataclass
class Record:
    """One message: topic, type, log time (ns) and a rosbags (ROS 2 Humble) message object."""

    topic: str
    msgtype: str
    log_ns: int
    msg: Any


def typestore(extra: dict[str, str] | None = None) -> Any:
    """rosbags' ROS 2 Humble typestore with the message definitions ``extra`` registered."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in (extra or {}).items():
        if name not in store.types:
            store.register(get_types_from_msg(text, name))
    return store


@dataclass
class Source:
    """A sample log decoded: its records and the typestore that knows their types."""

    records: list[Record]
    store: Any


def sample_records(path: Path, *, ground_truth: bool = False) -> Source:
    """Every message of a sample MCAP (mcap's reader, rosbags' CDR deserializer)."""
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        extra = {s.name: s.data.decode() for s in summary.schemas.values()}
        store = typestore({n: t for n, t in extra.items() if not n.startswith("sensor_msgs/")})
        records = []
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.topic.startswith(GROUND_TRUTH) and not ground_truth:
                continue
            msg = store.deserialize_cdr(message.data, schema.name)
            records.append(Record(channel.topic, schema.name, message.log_time, msg))
    return Source(records, store)


# -- how a rig writes its cameras ------------------------------------------------------------


@dataclass(frozen=True)
class Stream:
    """One image topic of a side: its name and encoding.

    ``encoding`` is an ``Image`` encoding (rgb8, bgra8, bayer_rggb8, mono16, ...) or
    ``compressed:<format string>`` for a ``CompressedImage`` (``compressed:png``,
    ``compressed:rgb8; jpeg compressed bgr8``; jpeg keeps the sample's JPEG bytes).
    """

    topic: str
    encoding: str


@dataclass(frozen=True)
class Rig:
    """How a real driver would have written the sample's stereo pair.

    ``images[side]`` are that side's image topics (the first is the one the rig is "about",
    the others are what a record-all bag adds); ``infos[side]`` its CameraInfo topic, or
    topics (several heads: each gets the same CameraInfo), or None (no CameraInfo, the
    calibration lives in a file). ``info`` is "frame" (one per image) or "once"
    (latched, before the first image). ``scale`` enlarges the images by an integer factor
    (nearest neighbour; K and P follow exactly). ``baseline`` multiplies the right ``P[0, 3]``
    (0: zero baseline, -1: wrong sign). ``demo_info`` keeps the sample's DemoInfo labels.
    """

    images: dict[str, tuple[Stream, ...]]
    infos: dict[str, str | tuple[str, ...] | None]
    info: str = "frame"
    scale: int = 1
    baseline: float = 1.0
    demo_info: bool = True
    frame_ids: dict[str, str] = field(
        default_factory=lambda: {"left": "left_optical", "right": "right_optical"}
    )

    def with_encoding(self, encoding: str) -> Rig:
        """The same rig with its main image topics in ``encoding``."""
        images = {s: (replace(v[0], encoding=encoding), *v[1:]) for s, v in self.images.items()}
        return replace(self, images=images)


def _pair(left: str, right: str, encoding: str) -> dict[str, tuple[Stream, ...]]:
    return {"left": (Stream(left, encoding),), "right": (Stream(right, encoding),)}


ZED = Rig(
    images=_pair(
        "/zed2/zed_node/left/image_rect_color", "/zed2/zed_node/right/image_rect_color", "bgra8"
    ),
    infos={"left": "/zed2/zed_node/left/camera_info", "right": "/zed2/zed_node/right/camera_info"},
    frame_ids={
        "left": "zed2_left_camera_optical_frame",
        "right": "zed2_right_camera_optical_frame",
    },
)
"""The ZED ROS 2 wrapper: bgra8 images, one CameraInfo per side."""


def _zed_all(side: str) -> tuple[Stream, ...]:
    ns = f"/zed2/zed_node/{side}"
    return (
        Stream(f"{ns}/image_rect_color", "bgra8"),
        Stream(f"{ns}/image_rect_gray", "mono8"),
        Stream(f"{ns}_raw/image_raw_color", "bgra8"),
        Stream(f"{ns}_raw/image_raw_gray", "mono8"),
        Stream(f"{ns}/image_rect_color/compressed", "compressed:bgra8; jpeg compressed bgr8"),
    )


ZED_RECORD_ALL = replace(ZED, images={s: _zed_all(s) for s in SIDES})
"""``ros2 bag record -a`` on a ZED: rectified and raw, colour and grey, compressed, per side."""

REALSENSE = Rig(
    images=_pair("/camera/infra1/image_rect_raw", "/camera/infra2/image_rect_raw", "mono8"),
    infos={"left": "/camera/infra1/camera_info", "right": "/camera/infra2/camera_info"},
    frame_ids={"left": "camera_infra1_optical_frame", "right": "camera_infra2_optical_frame"},
)
"""RealSense D4xx infrared pair (mono8, as the driver publishes it)."""

KALIBR = Rig(
    images=_pair("/cam0/image_raw", "/cam1/image_raw", "rgb8"),
    infos={"left": None, "right": None},
    frame_ids={"left": "cam0", "right": "cam1"},
)
"""Kalibr / EuRoC naming, no CameraInfo: the calibration is a camchain file."""

STEREO = Rig(
    images=_pair("/stereo/left/image_raw", "/stereo/right/image_raw", "rgb8"),
    infos={"left": "/stereo/left/camera_info", "right": "/stereo/right/camera_info"},
)
"""The sample's own names with raw ``Image`` messages (for encoding and calibration rows)."""


# -- pixels ----------------------------------------------------------------------------------


_FROM_RGB = {"bgr8": cv2.COLOR_RGB2BGR, "rgba8": cv2.COLOR_RGB2RGBA, "bgra8": cv2.COLOR_RGB2BGRA}


def encode(rgb: np.ndarray, encoding: str) -> tuple[np.ndarray, str]:
    """``(pixel array as the message holds it, Image encoding)`` of an RGB uint8 image."""
    if encoding == "rgb8":
        return np.ascontiguousarray(rgb), encoding
    if encoding in _FROM_RGB:  # channels reordered, alpha 255: OpenCV's one pass over the frame
        return cv2.cvtColor(rgb, _FROM_RGB[encoding]), encoding
    if encoding in ("rgb16", "bgr16"):
        order = rgb if encoding.startswith("rgb") else rgb[..., ::-1]
        return np.ascontiguousarray(order.astype("<u2") * 257), encoding
    if encoding in ("mono8", "mono16"):
        grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        return (grey if encoding == "mono8" else grey.astype("<u2") * 257), encoding
    if encoding in _YUV422_ORDER:  # what a V4L2 camera sends: BT.601 video range, 4:2:2
        return yuv422(rgb, _YUV422_ORDER[encoding]), encoding
    if encoding.startswith("bayer_") and encoding.endswith("8"):
        pattern = encoding[6:10]
        channel = {"r": 0, "g": 1, "b": 2}
        out = np.empty(rgb.shape[:2], np.uint8)
        for i, letter in enumerate(pattern):
            dy, dx = divmod(i, 2)
            out[dy::2, dx::2] = rgb[dy::2, dx::2, channel[letter]]
        return out, encoding
    raise ValueError(f"encoding {encoding!r} not written by the foreign-log builder")


_YUV422_ORDER = {"yuv422": "UYVY", "uyvy": "UYVY", "yuv422_yuy2": "YUYV", "yuyv": "YUYV"}


def yuv422(rgb: np.ndarray, order: str) -> np.ndarray:
    """``rgb`` (H, W even, 3) as packed 4:2:2 bytes (H, W, 2) in ``order`` (``UYVY``, ``YUYV``):
    BT.601 video-range Y per pixel, Cb and Cr averaged over each pair (numpy, not OpenCV)."""
    x = rgb.astype(np.float32)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    planes = {
        "Y": 16 + (65.481 * r + 128.553 * g + 24.966 * b) / 255,
        "U": 128 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255,
        "V": 128 + (112.0 * r - 93.786 * g - 18.214 * b) / 255,
    }
    for c in "UV":
        planes[c] = np.repeat((planes[c][:, 0::2] + planes[c][:, 1::2]) / 2, 2, axis=1)
    out = np.empty((rgb.shape[0], rgb.shape[1] * 2), np.uint8)
    for i, name in enumerate(order):  # 4 bytes per pixel pair: two Y, one U, one V
        plane = planes[name][:, (0 if name != "Y" else order[:i].count("Y")) :: 2]
        out[:, i::4] = np.clip(np.rint(plane), 0, 255).astype(np.uint8)
    return out.reshape(rgb.shape[0], rgb.shape[1], 2)


def _image_msg(store: Any, header: Any, rgb: np.ndarray, encoding: str) -> Any:
    pixels, enc = encode(rgb, encoding)
    height, width = pixels.shape[:2]
    data = pixels.reshape(height, -1).view(np.uint8).reshape(-1)
    cls = store.types[IMAGE]
    step = data.size // height
    return cls(header, height, width, enc, 0, step, np.ascontiguousarray(data))


def _compressed_msg(store: Any, header: Any, rgb: np.ndarray, fmt: str, jpeg: bytes | None) -> Any:
    cls = store.types[COMPRESSED]
    if "png" in fmt:
        ok, buf = cv2.imencode(".png", rgb[..., ::-1])
        assert ok
        data = buf.reshape(-1)
    elif jpeg is not None:
        data = np.frombuffer(jpeg, np.uint8)
    else:
        ok, buf = cv2.imencode(".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 95])
        assert ok
        data = buf.reshape(-1)
    return cls(header, fmt, np.ascontiguousarray(data))


# -- the rewrite -----------------------------------------------------------------------------


def _side(topic: str) -> str | None:
    return next((s for s in SIDES if f"/{s}/" in topic), None)


@functools.lru_cache(maxsize=1024)
def _decoded(jpeg: bytes) -> np.ndarray:
    """The RGB pixels of a sample frame (read-only; decoded once however many rigs rewrite it)."""
    rgb = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)[..., ::-1]
    rgb.flags.writeable = False
    return rgb


def rig_records(source: Source, rig: Rig) -> list[Record]:
    """The source's messages rewritten for ``rig`` (images, CameraInfo and DemoInfo only)."""
    store = source.store
    out: list[Record] = []
    sent_info: set[str] = set()
    for record in source.records:
        side = _side(record.topic)
        if record.msgtype == CAMERA_INFO and side is not None:
            topics = rig.infos[side]
            if topics is None or (rig.info == "once" and side in sent_info):
                continue
            sent_info.add(side)
            info = camera_info(store, record.msg, rig, side)
            for topic in (topics,) if isinstance(topics, str) else topics:
                out.append(Record(topic, CAMERA_INFO, record.log_ns, info))
        elif record.msgtype == COMPRESSED and side is not None:
            jpeg = bytes(record.msg.data)
            rgb = _decoded(jpeg)
            if rig.scale != 1:
                rgb = cv2.resize(  # exact s x s blocks (the same as np.repeat, 3x faster)
                    rgb, None, fx=rig.scale, fy=rig.scale, interpolation=cv2.INTER_NEAREST_EXACT
                )
                jpeg = None
            header = copy.copy(record.msg.header)
            header.frame_id = rig.frame_ids[side]
            for stream in rig.images[side]:
                if stream.encoding.startswith("compressed:"):
                    fmt = stream.encoding.split(":", 1)[1]
                    msg = _compressed_msg(store, header, rgb, fmt, jpeg)
                    out.append(Record(stream.topic, COMPRESSED, record.log_ns, msg))
                else:
                    msg = _image_msg(store, header, rgb, stream.encoding)
                    out.append(Record(stream.topic, IMAGE, record.log_ns, msg))
        elif record.topic == "/tpi/demo_info" and rig.demo_info:
            out.append(record)
    return out


def camera_info(store: Any, msg: Any, rig: Rig, side: str) -> Any:
    """The source's CameraInfo for ``rig``: scaled, baseline, frame id."""
    K = np.array(msg.k, np.float64).reshape(3, 3)
    P = np.array(msg.p, np.float64).reshape(3, 4)
    s = rig.scale
    for M in (K, P):
        M[:2, :] *= s
        M[:2, 2] += (s - 1) / 2  # pixel centres: old pixel i covers new pixels s*i .. s*i+s-1
    if side == "right":
        P[0, 3] *= rig.baseline
    model, D = str(msg.distortion_model), np.array(msg.d, np.float64)
    header = copy.copy(msg.header)
    header.frame_id = rig.frame_ids[side]
    return store.types[CAMERA_INFO](
        header,
        msg.height * s,
        msg.width * s,
        model,
        D,
        K.reshape(-1),
        np.array(msg.r, np.float64),
        P.reshape(-1),
        msg.binning_x,
        msg.binning_y,
        msg.roi,
    )


# -- calibration files (what camera_calibration and Kalibr write) ----------------------------


@dataclass(frozen=True)
class SideCalibration:
    """One camera's calibration as a file writes it."""

    width: int
    height: int
    K: np.ndarray
    D: np.ndarray
    R: np.ndarray
    P: np.ndarray
    model: str


def calibrations(records: Iterable[Record], rig: Rig | None = None) -> dict[str, SideCalibration]:
    """The first CameraInfo of each side of ``records`` (e.g. of a rig with CameraInfo)."""
    out: dict[str, SideCalibration] = {}
    for r in records:
        side = _side(r.topic) or ("left" if "0" in r.topic else "right")
        if r.msgtype == CAMERA_INFO and side not in out:
            m = r.msg
            out[side] = SideCalibration(
                int(m.width),
                int(m.height),
                np.array(m.k).reshape(3, 3),
                np.array(m.d),
                np.array(m.r).reshape(3, 3),
                np.array(m.p).reshape(3, 4),
                str(m.distortion_model),
            )
    return out


def _yaml_matrix(name: str, rows: int, cols: int, values: np.ndarray) -> str:
    data = ", ".join(repr(float(v)) for v in np.asarray(values).reshape(-1))
    return f"{name}:\n  rows: {rows}\n  cols: {cols}\n  data: [{data}]\n"


def ros_yaml(cal: SideCalibration, name: str) -> str:
    """A ROS camera_calibration YAML file (``camera_info_manager`` format)."""
    return (
        f"image_width: {cal.width}\nimage_height: {cal.height}\ncamera_name: {name}\n"
        + _yaml_matrix("camera_matrix", 3, 3, cal.K)
        + f"distortion_model: {cal.model}\n"
        + _yaml_matrix("distortion_coefficients", 1, len(cal.D), cal.D)
        + _yaml_matrix("rectification_matrix", 3, 3, cal.R)
        + _yaml_matrix("projection_matrix", 3, 4, cal.P)
    )


def kalibr_camchain(
    left: SideCalibration, right: SideCalibration, topics: Sequence[str], baseline: float
) -> str:
    """A Kalibr camchain YAML: cam0 and cam1, ``T_cn_cnm1`` of a parallel pair ``baseline`` apart.

    pinhole-radtan for plumb_bob lenses, pinhole-equidistant for fisheye ones.
    """
    parts = []
    for i, (cal, topic) in enumerate(zip((left, right), topics, strict=True)):
        model = "equidistant" if cal.model == "equidistant" else "radtan"
        K = cal.K
        intrinsics = (K[0, 0], K[1, 1], K[0, 2], K[1, 2])
        coeffs = cal.D[:4]
        lines = [
            f"cam{i}:",
            "  camera_model: pinhole",
            f"  intrinsics: [{', '.join(repr(float(v)) for v in intrinsics)}]",
            f"  distortion_model: {model}",
            f"  distortion_coeffs: [{', '.join(repr(float(c)) for c in coeffs)}]",
            f"  resolution: [{cal.width}, {cal.height}]",
            f"  rostopic: {topic}",
        ]
        if i == 1:
            lines += [
                "  T_cn_cnm1:",
                f"  - [1.0, 0.0, 0.0, {-baseline!r}]",
                "  - [0.0, 1.0, 0.0, 0.0]",
                "  - [0.0, 0.0, 1.0, 0.0]",
                "  - [0.0, 0.0, 0.0, 1.0]",
            ]
        parts.append("\n".join(lines))
    return "\n".join(parts) + "\n"


# -- writers (mcap's and rosbags' own) -------------------------------------------------------

FORMATS = ("mcap", "mcap-ros1", "ros2", "ros2-mcap", "ros1")


def write_log(path: Path, records: Sequence[Record], fmt: str = "mcap", store: Any = None) -> Path:
    """Write ``records`` with mcap's writer (``mcap``, ``mcap-ros1``) or rosbags' (bags)."""
    store = store or typestore()
    _register(store, records)
    if fmt in ("mcap", "mcap-ros1"):
        _write_mcap(path, records, store, ros1=fmt == "mcap-ros1")
    elif fmt in ("ros2", "ros2-mcap"):
        plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
        with Bag2Writer(path, version=8, storage_plugin=plugin) as writer:
            conns: dict[str, Any] = {}
            for r in records:
                if r.topic not in conns:
                    conns[r.topic] = writer.add_connection(r.topic, r.msgtype, typestore=store)
                writer.write(conns[r.topic], r.log_ns, store.serialize_cdr(r.msg, r.msgtype))
    elif fmt == "ros1":
        noetic = ros1_typestore(store, {r.msgtype for r in records})
        with Bag1Writer(path) as writer:
            conns = {}
            for r in records:
                if r.topic not in conns:
                    conns[r.topic] = writer.add_connection(r.topic, r.msgtype, typestore=noetic)
                raw = noetic.serialize_ros1(as_ros1(r.msg, noetic), r.msgtype)
                writer.write(conns[r.topic], r.log_ns, raw)
    else:
        raise ValueError(f"format {fmt!r} not one of {FORMATS}")
    return path


def ros1_typestore(store: Any, msgtypes: Iterable[str]) -> Any:
    """rosbags' ROS 1 Noetic typestore, with the non-standard ``msgtypes`` of ``store`` (the
    contract's tpi_msgs) registered from their definitions in ROS 1 spelling. A ROS 1 bag
    carries ROS 1 definitions: ``std_msgs/Header`` with its ``seq``, CameraInfo's ``D K R P``."""
    noetic = get_typestore(Stores.ROS1_NOETIC)
    for name in sorted(set(msgtypes) - set(noetic.types)):
        text, _ = store.generate_msgdef(name, ros_version=1)
        own = text.split("=" * 80)[0]  # the type itself; its dependencies are Noetic's
        noetic.register(get_types_from_msg(own, name))
    return noetic


def as_ros1(msg: Any, noetic: Any) -> Any:
    """A ROS 2 (Humble) message object as the ROS 1 message a ROS 1 driver publishes: the same
    values field by field (names matched ignoring case), ``Header.seq`` 0."""
    cls = noetic.types[msg.__msgtype__]
    values = {}
    for f in dataclasses.fields(cls):
        if f.name == "__msgtype__":
            continue
        if f.name == "seq" and msg.__msgtype__ == "std_msgs/msg/Header":
            values[f.name] = 0
            continue
        value = getattr(msg, f.name) if hasattr(msg, f.name) else getattr(msg, f.name.lower())
        if hasattr(value, "__msgtype__"):
            value = as_ros1(value, noetic)
        elif isinstance(value, list):
            value = [as_ros1(v, noetic) if hasattr(v, "__msgtype__") else v for v in value]
        values[f.name] = value
    return cls(**values)


def build(path: Path, source: Source, rig: Rig, fmt: str = "mcap") -> Path:
    """``source`` rewritten for ``rig`` into a log of format ``fmt`` at ``path``."""
    return write_log(path, rig_records(source, rig), fmt, source.store)


def _register(store: Any, records: Sequence[Record]) -> None:
    """Make sure ``store`` knows the records' types (the source's typestore may differ)."""
    missing = {r.msgtype for r in records} - set(store.types)
    if missing:
        raise ValueError(f"typestore lacks {sorted(missing)}; pass the Source's store")


def _write_mcap(path: Path, records: Sequence[Record], store: Any, *, ros1: bool) -> None:
    """mcap's writer: CDR with ROS 2 definitions, or (``ros1``) ROS 1 bytes and definitions; chunks
    uncompressed, as ``ros2 bag record -s mcap`` writes them by default (the sample logs and the
    ``mcap_*`` copies below have zstd chunks)."""
    noetic = ros1_typestore(store, {r.msgtype for r in records}) if ros1 else None
    with open(path, "wb") as stream:
        writer = McapWriter(stream, compression=CompressionType.NONE)
        writer.start(profile="ros1" if ros1 else "ros2", library="tests/foreign.py")
        channels: dict[str, int] = {}
        for r in records:
            if r.topic not in channels:
                if noetic is not None:
                    text, _ = noetic.generate_msgdef(r.msgtype, ros_version=1)
                    schema = writer.register_schema(
                        r.msgtype.replace("/msg/", "/"), "ros1msg", text.encode()
                    )
                else:
                    text, _ = store.generate_msgdef(r.msgtype, ros_version=2)
                    schema = writer.register_schema(r.msgtype, "ros2msg", text.encode())
                channels[r.topic] = writer.register_channel(
                    r.topic, "ros1" if ros1 else "cdr", schema
                )
            if noetic is not None:
                raw = noetic.serialize_ros1(as_ros1(r.msg, noetic), r.msgtype)
            else:
                raw = store.serialize_cdr(r.msg, r.msgtype)
            writer.add_message(channels[r.topic], r.log_ns, bytes(raw), r.log_ns)
        writer.finish()


# -- how a rig stamps its frames (header stamps, log time, frame rate) ---------------------------

FRAME_TYPES = (IMAGE, COMPRESSED, CAMERA_INFO)


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)


def _restamped(store: Any, msg: Any, stamp_ns: int) -> Any:
    """A copy of ``msg`` whose header stamp is ``stamp_ns`` (the original is left alone)."""
    out = copy.copy(msg)
    out.header = copy.copy(msg.header)
    sec, nanosec = divmod(int(stamp_ns), 10**9)
    out.header.stamp = store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
    return out


def lagged(source: Source, side: str = "right", lag_ns: int = 8_000_000) -> list[Record]:
    """``side``'s frames (images and CameraInfo) stamped and logged ``lag_ns`` later: a camera
    that is not hardware-synchronised with the other."""
    out = []
    for r in source.records:
        if r.msgtype in FRAME_TYPES and _side(r.topic) == side:
            msg = _restamped(source.store, r.msg, _stamp_ns(r.msg) + lag_ns)
            r = Record(r.topic, r.msgtype, r.log_ns + lag_ns, msg)
        out.append(r)
    return sorted(out, key=lambda r: r.log_ns)


def own_clock(source: Source, side: str = "right", offset_ns: int = 2 * 10**9) -> list[Record]:
    """``side``'s header stamps on a clock of its own (``offset_ns`` ahead: 2 s, less than the
    log lasts, so some frames of the two cameras still fall within a pairing tolerance of each
    other); log times as recorded: two cameras stamped by unsynchronised drivers."""
    out = []
    for r in source.records:
        if r.msgtype in FRAME_TYPES and _side(r.topic) == side:
            msg = _restamped(source.store, r.msg, _stamp_ns(r.msg) + offset_ns)
            r = Record(r.topic, r.msgtype, r.log_ns, msg)
        out.append(r)
    return out


def header_stamps(source: Source, how: str) -> list[Record]:
    """The frames with header stamps a broken driver writes; log times stay as recorded.

    ``how``: "zero" (never set), "constant" (set once: the first frame's stamp on every frame),
    "backwards" (the camera clock steps back by 1 s after the first 20 frames of each side).
    """
    first: dict[str, int] = {}
    seen: dict[str, int] = {}
    out = []
    for r in source.records:
        if r.msgtype in FRAME_TYPES and _side(r.topic) is not None:
            stamp = _stamp_ns(r.msg)
            first.setdefault(r.topic, stamp)
            seen[r.topic] = seen.get(r.topic, 0) + 1
            if how == "zero":
                stamp = 0
            elif how == "constant":
                stamp = first[r.topic]
            elif how == "backwards":
                stamp -= 10**9 if seen[r.topic] > 20 else 0
            else:
                raise ValueError(f"how {how!r} not one of zero, constant, backwards")
            r = Record(r.topic, r.msgtype, r.log_ns, _restamped(source.store, r.msg, stamp))
        out.append(r)
    return out


def dropped(records: Sequence[Record], side: str, frame: int) -> list[Record]:
    """``records`` without ``side``'s ``frame``-th image (and the CameraInfo logged with it)."""
    images = [r for r in records if r.msgtype in (IMAGE, COMPRESSED) and _side(r.topic) == side]
    gone = images[frame]
    return [
        r
        for r in records
        if not (_side(r.topic) == side and r.msgtype in FRAME_TYPES and r.log_ns == gone.log_ns)
    ]


def first_frames(source: Source, frames: int) -> Source:
    """``source`` cut after each side's first ``frames`` frames (an image and the CameraInfo of
    its header stamp); the messages that are no frames (DemoInfo) are all kept. A shorter
    recording of the same rig, for tests whose assertion does not depend on a log's length."""
    kept: dict[str, set[int]] = {}
    for side in SIDES:
        stamps = sorted(
            {_stamp_ns(r.msg) for r in source.records
             if r.msgtype in FRAME_TYPES and _side(r.topic) == side}
        )  # fmt: skip
        kept[side] = set(stamps[:frames])
    records = [
        r
        for r in source.records
        if r.msgtype not in FRAME_TYPES
        or _side(r.topic) is None
        or _stamp_ns(r.msg) in kept[_side(r.topic)]
    ]
    return Source(records, source.store)


def resampled(source: Source, rate_hz: float) -> list[Record]:
    """The sample (20 Hz) as a ``rate_hz`` camera would have recorded the same motion.

    Frame k of the new log is at ``t0 + k / rate_hz`` (header stamp and log time; the right
    camera keeps its offset from the left) and shows the sample frame nearest that time (off by
    at most half the sample's 50 ms, as often early as late): above 20 Hz frames are repeated
    (30 Hz: every other frame twice; 60 Hz: each three times), below it some are dropped (15 Hz:
    every fourth). The motion keeps its timing in seconds, so a template of it is the sample's
    at the frames both logs hold, up to what the repeated frames change in the smoothed fit.
    """
    by_stamp: dict[str, dict[int, list[Record]]] = {s: {} for s in SIDES}
    others = []
    for r in source.records:
        side = _side(r.topic)
        if r.msgtype in FRAME_TYPES and side is not None:
            by_stamp[side].setdefault(_stamp_ns(r.msg), []).append(r)  # image + its CameraInfo
        else:
            others.append(r)
    frames = {s: list(by_stamp[s].values()) for s in SIDES}
    t0 = min(r.log_ns for r in frames["left"][0])
    period = 50_000_000  # the sample's 20 Hz
    n = len(frames["left"])
    out = list(others)
    for side in SIDES:
        offset = min(r.log_ns for r in frames[side][0]) - t0
        k = 0
        while True:
            t = round(k * 1e9 / rate_hz)
            i = int(np.floor(t / period + 0.5))  # the nearest sample frame
            if i >= min(n, len(frames[side])):
                break
            for r in frames[side][i]:
                stamp = t0 + offset + t
                msg = _restamped(source.store, r.msg, stamp)
                out.append(Record(r.topic, r.msgtype, stamp, msg))
            k += 1
    return sorted(out, key=lambda r: r.log_ns)


# -- MCAP as other recorders write it: streaming (no summary), ros1-encoded, ros2idl schemas -----

SEPARATOR = "=" * 80

COMPRESSED_IMAGE_IDL = "\n".join(
    [
        SEPARATOR,
        "IDL: sensor_msgs/msg/CompressedImage",
        "module sensor_msgs {",
        "  module msg {",
        "    struct CompressedImage {",
        "      std_msgs::msg::Header header;",
        "      string format;",
        "      sequence<uint8> data;",
        "    };",
        "  };",
        "};",
        SEPARATOR,
        "IDL: std_msgs/msg/Header",
        "module std_msgs {",
        "  module msg {",
        "    struct Header {",
        "      builtin_interfaces::msg::Time stamp;",
        "      string frame_id;",
        "    };",
        "  };",
        "};",
        SEPARATOR,
        "IDL: builtin_interfaces/msg/Time",
        "module builtin_interfaces {",
        "  module msg {",
        "    struct Time {",
        "      int32 sec;",
        "      uint32 nanosec;",
        "    };",
        "  };",
        "};",
        "",
    ]
)
"""``sensor_msgs/msg/CompressedImage`` as the ros2idl schema a ROS 2 IDL-based recorder writes."""


def _copy_mcap(src: Path, dst: Path, writer: McapWriter, idl: dict[str, str] | None = None) -> Path:
    """Every message and metadata record of ``src`` into ``writer`` (started here, finished)."""
    idl = idl or {}
    writer.start(profile="ros2", library="tests (mcap writer)")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    with src.open("rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.id not in channels:
                if schema.id not in schemas:
                    encoding, data = "ros2msg", schema.data
                    if schema.name in idl:
                        encoding, data = "ros2idl", idl[schema.name].encode()
                    schemas[schema.id] = writer.register_schema(schema.name, encoding, data)
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id]
                )
            writer.add_message(
                channels[channel.id], message.log_time, message.data, message.publish_time
            )
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
    writer.finish()
    return dst


def mcap_without_summary(src: Path, dst: Path) -> Path:
    """``src`` rewritten as a streaming recorder does: chunked, no index, no summary section."""
    with dst.open("wb") as out:
        writer = McapWriter(
            out,
            index_types=IndexType.NONE,
            repeat_channels=False,
            repeat_schemas=False,
            use_statistics=False,
            use_summary_offsets=False,
        )
        return _copy_mcap(src, dst, writer)


def mcap_compressed(src: Path, dst: Path, compression: CompressionType) -> Path:
    """``src`` rewritten by mcap's writer with ``compression`` chunks (lz4, zstd, none)."""
    with dst.open("wb") as out:
        return _copy_mcap(src, dst, McapWriter(out, compression=compression))


def mcap_ros2idl(src: Path, dst: Path, idl: dict[str, str] | None = None) -> Path:
    """``src`` with the schemas named in ``idl`` (default: CompressedImage) given as ros2idl."""
    with dst.open("wb") as out:
        idl = {"sensor_msgs/msg/CompressedImage": COMPRESSED_IMAGE_IDL} if idl is None else idl
        return _copy_mcap(src, dst, McapWriter(out), idl)


def mcap_ros1(bag: Path, dst: Path) -> Path:
    """A ROS 1 bag's messages (ROS 1 bytes, ros1msg definitions) in an MCAP file (ros1 profile)."""
    with dst.open("wb") as out, Bag1Reader(bag) as reader:
        writer = McapWriter(out)
        writer.start(profile="ros1", library="tests (mcap writer)")
        channels: dict[str, int] = {}
        for conn in reader.connections:
            name = conn.msgtype.replace("/msg/", "/")  # ROS 1 spells types pkg/Name
            schema = writer.register_schema(name, "ros1msg", conn.msgdef.data.encode())
            channels[conn.topic] = writer.register_channel(
                conn.topic, "ros1", schema, {"md5sum": conn.digest}
            )
        for conn, stamp, raw in reader.messages():
            writer.add_message(channels[conn.topic], stamp, bytes(raw), stamp)
        writer.finish()
    return dst
