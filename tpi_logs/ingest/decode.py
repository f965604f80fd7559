"""Decoded messages → numpy: images to RGB, CameraInfo to ``Calibration``, stamps, labels.

Accepts the ROS 2 field names and the ROS 1 ones (``K``/``D``/``R``/``P``) so a message decoded
from any log format reads the same.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from tpi_logs.errors import LogError
from tpi_logs.ingest import compressed
from tpi_logs.template import Calibration, Labels

ENCODINGS: dict[str, int] = {"rgb8": 3, "bgr8": 3, "mono8": 1}
"""Raw ``Image`` encodings ingest reads, with their channel counts."""


def stamp_ns(msg: Any) -> int:
    """The header stamp in integer nanoseconds."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(getattr(stamp, "nanosec", 0))


def _field(msg: Any, name: str) -> Any:
    return getattr(msg, name) if hasattr(msg, name) else getattr(msg, name.upper())


def image_rgb(
    msg: Any, where: str, max_size: tuple[int, int] = compressed.MAX_IMAGE_SIZE
) -> np.ndarray:
    """An ``Image`` (rgb8, bgr8, mono8) or ``CompressedImage`` (jpeg, png) as RGB (H, W, 3).

    Frames larger than ``max_size`` ``(width, height)`` are refused before they are decoded.
    """
    if hasattr(msg, "format"):
        return compressed.decode_rgb(bytes(msg.data), where, max_size)
    encoding = str(msg.encoding).lower()
    if encoding not in ENCODINGS:
        raise LogError(
            where, f"image encoding {msg.encoding!r} not supported ({', '.join(ENCODINGS)})"
        )
    height, width, step, channels = (
        int(msg.height),
        int(msg.width),
        int(msg.step),
        ENCODINGS[encoding],
    )
    compressed.check_size(width, height, max_size, where)
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if height <= 0 or width <= 0 or step < width * channels or data.size < step * height:
        raise LogError(
            where,
            f"image of {data.size} bytes does not hold {width}x{height} {encoding} (step {step})",
        )
    pixels = data[: step * height].reshape(height, step)[:, : width * channels]
    pixels = pixels.reshape(height, width, channels)
    if encoding == "mono8":
        return cv2.cvtColor(pixels, cv2.COLOR_GRAY2RGB)
    if encoding == "bgr8":
        return cv2.cvtColor(pixels, cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(pixels)


def calibration(msg: Any, where: str) -> Calibration:
    """A ``CameraInfo`` as ``Calibration``; an uncalibrated (zero) K or P is an error."""
    K = np.asarray(_field(msg, "k"), dtype=np.float64).reshape(3, 3)
    P = np.asarray(_field(msg, "p"), dtype=np.float64).reshape(3, 4)
    R = np.asarray(_field(msg, "r"), dtype=np.float64).reshape(3, 3)
    D = np.asarray(_field(msg, "d"), dtype=np.float64).reshape(-1)
    width, height = int(msg.width), int(msg.height)
    if not (K[0, 0] > 0 and K[1, 1] > 0 and P[0, 0] > 0 and P[1, 1] > 0):
        raise LogError(where, "CameraInfo has no calibration (K or P is zero)")
    if width <= 0 or height <= 0:
        raise LogError(where, f"CameraInfo has no image size ({width}x{height})")
    if not np.isfinite(np.concatenate([K.ravel(), P.ravel(), R.ravel(), D])).all():
        raise LogError(where, "CameraInfo holds NaN or infinite values")
    if abs(np.linalg.det(R)) < 0.5:
        R = np.eye(3)  # an unset R (all zeros) means no rectification
    model = str(msg.distortion_model) or "plumb_bob"
    if model not in ("plumb_bob", "rational_polynomial") and D.any():
        raise LogError(where, f"distortion model {model!r} not supported")
    return Calibration(width, height, K, D, R, P, model, str(msg.header.frame_id))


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
