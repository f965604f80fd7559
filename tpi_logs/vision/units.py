"""The unit of every pixel threshold: pixels of a 240-row image, scaled to the image at hand.

Thresholds in ``vision`` and ``ingest`` (marker edge margins, minimum areas, the motion onset,
the epipolar tolerance, the smoothing bound) are written for an image whose short side is
``REFERENCE_SHORT_SIDE`` pixels and multiplied by :func:`pixel_scale` for the image they are
used on, so a 640x480 or 1280x720 camera sees the same thresholds in terms of the scene as a
320x240 one (areas scale with its square). Nothing else assumes an image size.

Thresholds on *rectified* pixels (the smoothing bound, the epipolar tolerance, the motion onset,
the waypoint tolerance) use :func:`rectified_scale` instead: a rectified pixel of ``P`` is
``P[0,0] / K[0,0]`` raw pixels wide, so a reference pixel of the raw image is that many times
``pixel_scale`` rectified pixels, whatever focal length the rectification chose (the sample's
CameraInfo, ``stereoRectify`` on a Kalibr camchain): the same raw readings then give the same
template up to the map between the two rectifications.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tpi_logs.template import Calibration

REFERENCE_SHORT_SIDE = 240
"""Short side (px) of the image the pixel thresholds are stated for."""


def pixel_scale(width: int, height: int) -> float:
    """Pixels of a ``width`` x ``height`` image per reference pixel: ``min(w, h) / 240``."""
    if width <= 0 or height <= 0:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    return min(width, height) / REFERENCE_SHORT_SIDE


def rectified_scale(cal: Calibration) -> float:
    """Rectified pixels of ``cal.P`` per reference pixel of the raw image.

    ``pixel_scale(width, height) * sqrt(P[0,0] P[1,1] / (K[0,0] K[1,1]))``: the raw image's
    reference pixel mapped through the rectification at the principal point (the geometric mean
    of the two axes' gains).
    """
    gain = math.sqrt((cal.P[0, 0] * cal.P[1, 1]) / (cal.K[0, 0] * cal.K[1, 1]))
    if not math.isfinite(gain) or gain <= 0:
        raise ValueError(f"calibration: focal lengths of K and P must be positive, got {gain}")
    return pixel_scale(cal.width, cal.height) * gain


def rectified_px(value: float, cal: Calibration) -> float:
    """A threshold of ``value`` reference pixels in rectified pixels of ``cal.P``."""
    return value * rectified_scale(cal)


def scaled_px(value: float, width: int, height: int) -> float:
    """A threshold of ``value`` reference pixels in pixels of this image."""
    return value * pixel_scale(width, height)


def odd_kernel(size: int, width: int, height: int) -> int:
    """A ``size``-px (odd) morphology kernel scaled to this image, kept odd and at least 1."""
    scaled = max(1, round(size * pixel_scale(width, height)))
    return scaled if scaled % 2 else scaled + 1
