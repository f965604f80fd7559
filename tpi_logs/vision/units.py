"""The unit of every pixel threshold: pixels of a 240-row image, scaled to the image at hand.

Thresholds in ``vision`` and ``ingest`` (marker edge margins, minimum areas, the motion onset,
the epipolar tolerance, the smoothing bound) are written for an image whose short side is
``REFERENCE_SHORT_SIDE`` pixels and multiplied by :func:`pixel_scale` for the image they are
used on, so a 640x480 or 1280x720 camera sees the same thresholds in terms of the scene as a
320x240 one (areas scale with its square). Nothing else assumes an image size.
"""

from __future__ import annotations

REFERENCE_SHORT_SIDE = 240
"""Short side (px) of the image the pixel thresholds are stated for."""


def pixel_scale(width: int, height: int) -> float:
    """Pixels of a ``width`` x ``height`` image per reference pixel: ``min(w, h) / 240``."""
    if width <= 0 or height <= 0:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    return min(width, height) / REFERENCE_SHORT_SIDE


def scaled_px(value: float, width: int, height: int) -> float:
    """A threshold of ``value`` reference pixels in pixels of this image."""
    return value * pixel_scale(width, height)


def odd_kernel(size: int, width: int, height: int) -> int:
    """A ``size``-px (odd) morphology kernel scaled to this image, kept odd and at least 1."""
    scaled = max(1, round(size * pixel_scale(width, height)))
    return scaled if scaled % 2 else scaled + 1
