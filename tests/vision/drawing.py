"""Test images drawn with OpenCV in the sample world's conventions: RGB uint8, raw pixels."""

from __future__ import annotations

import cv2
import numpy as np

SUPERSAMPLE = 8


def background(rng: np.random.Generator, shape: tuple[int, int] = (240, 320)) -> np.ndarray:
    """A low-saturation, smoothly varying grey-brown table, float RGB."""
    h, w = shape
    # a row of sines times a column of cosines: the arithmetic of each pixel of the full grid's
    xx, yy = np.arange(w)[None, :], np.arange(h)[:, None]
    base = 120 + (40 * np.sin(xx / 37.0 + rng.uniform(0, 6))) * np.cos(yy / 23.0)
    tint = np.array([1.05, 1.0, 0.92])
    return base[..., None] * tint


def draw_disc(
    image: np.ndarray, centre: np.ndarray, radius: float, rgb: tuple[int, int, int], shade: float
) -> None:
    """Blend an area-sampled (anti-aliased) disc into a float RGB image, in place.

    The disc is drawn on an 8x supersampled coverage tile and averaged down, so each pixel's
    weight is its covered fraction; pixel centres are at integer coordinates.
    """
    s = SUPERSAMPLE
    x0, y0 = int(np.floor(centre[0] - radius - 2)), int(np.floor(centre[1] - radius - 2))
    size = int(np.ceil(2 * radius + 5))
    tile = np.zeros((size * s, size * s), np.uint8)
    shift = 8
    cx = ((centre[0] - x0 + 0.5) * s - 0.5) * (1 << shift)
    cy = ((centre[1] - y0 + 0.5) * s - 0.5) * (1 << shift)
    cv2.circle(
        tile, (round(cx), round(cy)), round(radius * s * (1 << shift)), 255, -1, cv2.LINE_8, shift
    )
    alpha = cv2.resize(tile.astype(np.float64) / 255.0, (size, size), interpolation=cv2.INTER_AREA)
    # shading: brightness falls off across the disc (a light from the upper left)
    yy, xx = np.mgrid[0:size, 0:size]
    light = shade * (1.0 - 0.06 * ((xx + x0 - centre[0]) + (yy + y0 - centre[1])) / max(radius, 1))
    colour = np.asarray(rgb, float)[None, None, :] * light[..., None]
    region = image[y0 : y0 + size, x0 : x0 + size]
    region[:] = alpha[..., None] * colour + (1 - alpha[..., None]) * region


def finish(
    image: np.ndarray, rng: np.random.Generator, noise: float, jpeg: int | None
) -> np.ndarray:
    """Add Gaussian sensor noise, quantise to uint8 and optionally JPEG round-trip (RGB)."""
    out = np.clip(image + rng.normal(0, noise, image.shape), 0, 255).round().astype(np.uint8)
    if jpeg is not None:
        ok, buf = cv2.imencode(".jpg", out[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, jpeg])
        assert ok
        out = np.ascontiguousarray(cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1])
    return out
