"""Decoded contract messages → numpy: images to RGB, CameraInfo to ``Calibration``, stamps,
labels, tracked markers.

The inverse of the writers' message builders, so ingest, planning, the viewer and the ground
truth all read a camera message the same way. Accepts the ROS 2 field names and the ROS 1 ones
(``K``/``D``/``R``/``P``) so a message decoded from any log format reads the same.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from tpi_logs.errors import LogError
from tpi_logs.logs import compressed
from tpi_logs.template import Calibration, Labels
from tpi_logs.vision.undistort import MODELS, pinhole_coefficients

ENCODINGS: dict[str, int] = {
    "rgb8": 3,
    "bgr8": 3,
    "rgba8": 4,
    "bgra8": 4,
    "rgb16": 3,
    "bgr16": 3,
    "bayer_rggb8": 1,
    "bayer_bggr8": 1,
    "bayer_gbrg8": 1,
    "bayer_grbg8": 1,
    "bayer_rggb16": 1,
    "bayer_bggr16": 1,
    "bayer_gbrg16": 1,
    "bayer_grbg16": 1,
    "yuv422": 2,
    "uyvy": 2,
    "yuv422_yuy2": 2,
    "yuyv": 2,
    "mono8": 1,
    "mono16": 1,
    "8uc1": 1,
    "8uc3": 3,
    "8uc4": 4,
}
"""Raw ``Image`` encodings ingest reads, with their bytes per pixel (16-bit ones are scaled to 8;
the 4:2:2 ones hold two bytes a pixel, a chroma sample shared by each pair of pixels). OpenCV's
type names (``8UC3``, ``8UC4``: what ``cv_bridge.cv2_to_imgmsg`` writes without an encoding) are
OpenCV's channel order, BGR and BGRA, as cv_bridge and Foxglove read them; ``8UC1`` is grey."""

_BGR_ORDER = frozenset({"bgr8", "bgra8", "bgr16", "8uc3", "8uc4"})

MONO: frozenset[str] = frozenset({"mono8", "mono16", "8uc1", "16uc1"})
"""Grey encodings: fine for the scene, useless for colour markers."""

_BAYER = {  # OpenCV names a Bayer pattern by the 2x2 block one row and column in
    "bayer_rggb8": cv2.COLOR_BayerBG2RGB,
    "bayer_bggr8": cv2.COLOR_BayerRG2RGB,
    "bayer_gbrg8": cv2.COLOR_BayerGR2RGB,
    "bayer_grbg8": cv2.COLOR_BayerGB2RGB,
}
_BAYER.update({name[:-1] + "16": code for name, code in _BAYER.items()})  # scaled to 8 bit first
"""Bilinear demosaicing. OpenCV's edge-aware (``_EA``) and variable-number-of-gradients
(``_VNG``) variants give no better template of the sample world's bayer_rggb8 rewrite against
its ground truth (median px error 0.092 bilinear, 0.092 VNG, 0.095 edge-aware; median 3-D error
1.31, 1.40, 1.45 mm; the colour original 0.069 px, 0.70 mm), and cost more."""

_YUV422 = {
    "yuv422": cv2.COLOR_YUV2RGB_UYVY,  # ROS's name for U Y0 V Y1 (cv_bridge reads it so)
    "uyvy": cv2.COLOR_YUV2RGB_UYVY,
    "yuv422_yuy2": cv2.COLOR_YUV2RGB_YUY2,  # Y0 U Y1 V, what V4L2 (usb_cam) cameras send
    "yuyv": cv2.COLOR_YUV2RGB_YUY2,
}
"""4:2:2 YUV, BT.601 video range, as cv_bridge converts it (OpenCV's ``cvtColor``)."""


def mono_problem(topic: str, encoding: str) -> str:
    """The one-line refusal for grey images when the markers are found by colour."""
    return (
        f"{topic} is {encoding}: colour markers need colour images (record a colour stream, or "
        "give the markers on a TrackedMarkers topic and pass --markers tracker)"
    )


def stamp_ns(msg: Any) -> int:
    """The header stamp in integer nanoseconds."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(getattr(stamp, "nanosec", 0))


def _field(msg: Any, name: str) -> Any:
    return getattr(msg, name) if hasattr(msg, name) else getattr(msg, name.upper())


def encoding_of(msg: Any) -> str:
    """What an image message holds: its ``Image`` encoding, or ``compressed:<format>``."""
    if hasattr(msg, "format"):
        return f"compressed:{msg.format}"
    return str(msg.encoding).lower()


def is_mono(encoding: str) -> bool:
    """True for grey encodings, raw or compressed (``compressed:mono8; jpeg compressed mono8``).

    A bare compressed format (``jpeg``, ``png``) says nothing: only its bytes do.
    """
    if encoding.startswith("compressed:"):
        encoding = encoding.split(":", 1)[1].split(";")[0].strip()
    return encoding.lower() in MONO


def split_side_by_side(rgb: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """The left and right halves (H, W/2, 3) of a frame (H, W, 3) holding both cameras side by
    side, left camera on the left (the ZED wrapper's ``stereo/image_rect_color``), as contiguous
    arrays; an odd width is a ``LogError`` naming ``where``."""
    height, width = rgb.shape[:2]
    if width % 2:
        raise LogError(
            where,
            f"a {width}x{height} side-by-side frame has an odd width: it cannot be split into "
            "left and right halves of one size",
        )
    half = width // 2
    return np.ascontiguousarray(rgb[:, :half]), np.ascontiguousarray(rgb[:, half:])


def image_rgb(
    msg: Any, where: str, max_size: tuple[int, int] = compressed.MAX_IMAGE_SIZE
) -> np.ndarray:
    """An ``Image`` or ``CompressedImage`` as RGB (H, W, 3) uint8; grey frames as grey RGB.

    ``Image``: the encodings of ``ENCODINGS`` (Bayer demosaiced by OpenCV, 4:2:2 YUV converted
    by OpenCV, 16 bit scaled to 8, alpha dropped, ``is_bigendian`` honoured, ``8UC3``/``8UC4``
    in OpenCV's BGR order).
    ``CompressedImage``: jpeg or png under any image_transport format string (the bytes say
    which). Frames larger than ``max_size`` ``(width, height)`` are refused before they are
    decoded. Whether grey frames will do is the caller's question (``is_mono``,
    ``mono_problem``).
    """
    if hasattr(msg, "format"):
        if "compresseddepth" in str(msg.format).lower():
            raise LogError(where, f"compressed depth image (format {msg.format!r}), not a camera")
        return compressed.decode_rgb(bytes(msg.data), where, max_size)
    encoding = str(msg.encoding).lower()
    if encoding not in ENCODINGS:
        raise LogError(
            where, f"image encoding {msg.encoding!r} not supported ({', '.join(ENCODINGS)})"
        )
    wide = encoding.endswith("16")
    if encoding in _YUV422 and int(msg.width) % 2:
        raise LogError(where, f"{encoding} image of odd width {msg.width} (pixels come in pairs)")
    height, width, step, channels = (
        int(msg.height),
        int(msg.width),
        int(msg.step),
        ENCODINGS[encoding],
    )
    compressed.check_size(width, height, max_size, where)
    row = width * channels * (2 if wide else 1)
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if height <= 0 or width <= 0 or step < row or data.size < step * height:
        raise LogError(
            where,
            f"image of {data.size} bytes does not hold {width}x{height} {encoding} (step {step})",
        )
    rows = data[: step * height].reshape(height, step)[:, :row]
    if wide:
        order = ">u2" if int(getattr(msg, "is_bigendian", 0)) else "<u2"
        pixels = (np.ascontiguousarray(rows).view(order) >> 8).astype(np.uint8)
    else:
        pixels = rows
    pixels = pixels.reshape(height, width, channels)
    if encoding in _YUV422:
        return cv2.cvtColor(np.ascontiguousarray(pixels), _YUV422[encoding])
    if encoding in _BAYER:
        return cv2.cvtColor(np.ascontiguousarray(pixels[..., 0]), _BAYER[encoding])
    if channels == 1:
        return cv2.cvtColor(np.ascontiguousarray(pixels[..., 0]), cv2.COLOR_GRAY2RGB)
    if encoding in _BGR_ORDER:
        return np.ascontiguousarray(pixels[..., 2::-1])
    return np.ascontiguousarray(pixels[..., :3])


MAX_FOCAL_RATIO = 1000
"""A focal length above this many times the image size (a field of view under 0.06°) is refused."""


def calibration(msg: Any, where: str) -> Calibration:
    """A ``CameraInfo`` as ``Calibration``; an uncalibrated (zero) K or P is an error."""
    K = np.asarray(_field(msg, "k"), dtype=np.float64).reshape(3, 3)
    P = np.asarray(_field(msg, "p"), dtype=np.float64).reshape(3, 4)
    R = np.asarray(_field(msg, "r"), dtype=np.float64).reshape(3, 3)
    D = np.asarray(_field(msg, "d"), dtype=np.float64).reshape(-1)
    width, height = int(msg.width), int(msg.height)
    K, P, width, height = _delivered(msg, K, P, width, height, where)
    if not np.isfinite(np.concatenate([K.ravel(), P.ravel(), R.ravel(), D])).all():
        raise LogError(where, "CameraInfo holds NaN or infinite values")
    if not (K[0, 0] > 0 and K[1, 1] > 0 and P[0, 0] > 0 and P[1, 1] > 0):
        raise LogError(
            where,
            "CameraInfo has no calibration (K or P is zero): calibrate the camera, or pass "
            "--calibration FILE (ROS camera_calibration YAML per camera, or a Kalibr camchain)",
        )
    if width <= 0 or height <= 0:
        raise LogError(where, f"CameraInfo has no image size ({width}x{height})")
    focal = max(K[0, 0], K[1, 1], P[0, 0], P[1, 1])
    if focal > MAX_FOCAL_RATIO * max(width, height):
        raise LogError(
            where,
            f"CameraInfo focal length {focal:.3g} px is implausible for a {width}x{height} image "
            f"(more than {MAX_FOCAL_RATIO}x its size)",
        )
    if abs(np.linalg.det(R)) < 0.5:
        R = np.eye(3)  # an unset R (all zeros) means no rectification
    model = str(msg.distortion_model) or "plumb_bob"
    model = {"fisheye": "equidistant", "kannala_brandt": "equidistant"}.get(model, model)
    if model not in MODELS and D.any():
        raise LogError(
            where, f"distortion model {model!r} not supported (one of {', '.join(MODELS)})"
        )
    if model == "equidistant" and D.size not in (0, 4):
        raise LogError(where, f"equidistant distortion needs 4 coefficients, got {D.size}")
    if model != "equidistant":
        pinhole = pinhole_coefficients(D)
        if pinhole is None:
            raise LogError(
                where,
                f"{model} distortion with {D.size} coefficients (the pinhole model has at most 14)",
            )
        D = pinhole
    return Calibration(width, height, K, D, R, P, model, str(msg.header.frame_id))


def _delivered(
    msg: Any, K: np.ndarray, P: np.ndarray, width: int, height: int, where: str
) -> tuple[np.ndarray, np.ndarray, int, int]:
    """``K``, ``P`` and size of the image a camera delivers, from a CameraInfo that calibrates the
    full sensor and says the image is a region of it (``roi``) and/or binned (REP 104: the ROI
    in full-resolution pixels, binning after it).

    Exact for every lens model, whose distortion acts on normalised coordinates: a delivered
    pixel ``u`` covers full-resolution pixels ``x0 + b u .. x0 + b u + b - 1``, centred on
    ``x0 + b u + (b - 1) / 2``, so ``fx -> fx / b`` and ``cx -> (cx - x0 - (b - 1) / 2) / b``
    (rows of ``P`` alike, its ``Tx`` scaled with ``fx``). image_geometry leaves out the
    half-pixel term, 0.25 px at 2x2 binning.
    """
    bx, by = int(getattr(msg, "binning_x", 0) or 1), int(getattr(msg, "binning_y", 0) or 1)
    roi = getattr(msg, "roi", None)
    x0, y0, w, h = (
        (int(roi.x_offset), int(roi.y_offset), int(roi.width), int(roi.height))
        if roi is not None
        else (0, 0, 0, 0)
    )
    if (bx, by) == (1, 1) and (w == 0 or (x0, y0, w, h) == (0, 0, width, height)):
        return K, P, width, height  # the whole sensor, unbinned (an unset ROI is all zeros)
    if bx < 1 or by < 1:
        raise LogError(where, f"CameraInfo binning {bx}x{by} is not a positive factor")
    if w == 0 or h == 0:
        x0, y0, w, h = 0, 0, width, height
    if x0 + w > width or y0 + h > height:
        raise LogError(
            where, f"CameraInfo region of interest {w}x{h}+{x0}+{y0} exceeds {width}x{height}"
        )
    K, P = K.copy(), P.copy()
    for M in (K, P):
        for row, b, offset in ((0, bx, x0), (1, by, y0)):
            M[row, 2] -= (offset + (b - 1) / 2) * M[2, 2]
            M[row] /= b
    return K, P, w // bx, h // by


def labels(msg: Any) -> tuple[str, Labels]:
    """``(kind, labels)`` of a ``DemoInfo`` message; unknown values are 0."""
    return str(msg.kind), Labels(int(msg.experiment), int(msg.subject), int(msg.trial))


def tracked_markers(msg: Any, names: tuple[str, ...], where: str) -> tuple[np.ndarray, bool]:
    """``((m, 2) pixels in ``names`` order, NaN where not visible; rectified flag)``."""
    out = np.full((len(names), 2), np.nan)
    if len(msg.positions) != len(msg.names) or len(msg.visible) != len(msg.names):
        raise LogError(where, "TrackedMarkers with names, positions and visible of unequal length")
    index = {str(n): i for i, n in enumerate(msg.names)}
    for k, name in enumerate(names):
        i = index.get(name)
        if i is not None and bool(msg.visible[i]):
            out[k] = (float(msg.positions[i].x), float(msg.positions[i].y))
    return out, bool(msg.rectified)
