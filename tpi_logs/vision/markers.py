"""Marker extraction by colour segmentation (after Bruce et al.'s CMVision), gaps, the black patch.

Each marker colour is a box of thresholds in YUV; its connected components are found and the
largest is the marker. The box only has to catch the marker's core: the sub-pixel position is
the centroid of a per-pixel *coverage* estimate over the component and a 2 px margin around it
(pixel sizes here are reference pixels, scaled to the image: ``vision.units``; the margin and
the ring are grown on the reference grid, so they cover the same part of the scene at any
resolution: ``blobs._on_reference_grid``),
``alpha = <p - background, marker - background> / |marker - background|^2`` in YUV with chroma
weighted 3x, ``marker`` the component's mean colour, ``background`` the median of a ring around
it, rescaled so that the brightest quarter of the component counts as fully covered and clipped
to [0, 1]. For an anti-aliased disc alpha is the pixel's covered fraction, so the centroid is
the disc's, and the clip keeps the shading across the disc from pulling it.
All positions here are *raw* (distorted) pixels, pixel centres at integers (OpenCV).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from tpi_logs.errors import TpiError
from tpi_logs.template import MARKER_RGB, MARKERS
from tpi_logs.vision import blobs, blobs_numpy
from tpi_logs.vision.units import odd_kernel, pixel_scale

_RGB_TO_YUV = np.array(
    [[0.299, 0.587, 0.114], [-0.14713, -0.28886, 0.436], [0.615, -0.51499, -0.10001]]
)
"""OpenCV's ``COLOR_RGB2YUV`` (U, V offset by 128)."""


def rgb_to_yuv(rgb: np.ndarray) -> np.ndarray:
    """YUV (U, V offset by 128, as OpenCV) of RGB values ``(..., 3)`` in 0-255, as float."""
    yuv = np.asarray(rgb, dtype=np.float64) @ _RGB_TO_YUV.T
    yuv[..., 1:] += 128.0
    return yuv


@dataclass(frozen=True)
class ColourClass:
    """One colour class: inclusive YUV threshold boxes and the smallest component it accepts."""

    name: str
    y: tuple[float, float]
    u: tuple[float, float]
    v: tuple[float, float]
    min_area: int = 2

    @classmethod
    def around(
        cls,
        name: str,
        rgb: tuple[int, int, int],
        *,
        shade: tuple[float, float] = (0.35, 1.1),
        margin: tuple[float, float, float] = (25.0, 14.0, 14.0),
        min_area: int = 2,
    ) -> ColourClass:
        """The box that holds ``rgb`` under brightness factors in ``shade``, widened by ``margin``.

        Shading scales Y and the chroma offsets (U - 128, V - 128) together, so the box spans
        the colour at both ends of ``shade``; ``margin`` (Y, U, V) absorbs noise and JPEG.
        """
        ends = np.stack([rgb_to_yuv(np.asarray(rgb, float) * s) for s in shade])
        lo = np.clip(ends.min(0) - margin, 0, 255)
        hi = np.clip(ends.max(0) + margin, 0, 255)
        y, u, v = ((float(a), float(b)) for a, b in zip(lo, hi, strict=True))
        return cls(name, y, u, v, min_area)

    def mask(self, yuv: np.ndarray) -> np.ndarray:
        """uint8 mask (255 inside the box) of a uint8 YUV image."""
        lo = np.array([self.y[0], self.u[0], self.v[0]])
        hi = np.array([self.y[1], self.u[1], self.v[1]])
        return cv2.inRange(yuv, np.ceil(lo), np.floor(hi))


DEFAULT_MARKER_CLASSES: tuple[ColourClass, ...] = tuple(
    ColourClass.around(name, MARKER_RGB[name]) for name in MARKERS
)
"""One class per marker of ``MARKERS``, in that order, fitted to the sample world's colours."""

_MARGIN = 2  # px around a component where partly covered pixels are weighted in
_RING = 2  # px of background ring beyond the margin
_FULL_PERCENTILE = 75.0  # core pixels at or above this percentile count as fully covered
_YUV_WEIGHTS = np.array([1.0, 3.0, 3.0])
"""Coverage is measured mostly in chroma: shading and the table vary in luminance, not hue."""
_SUPPORT_KERNEL = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * _MARGIN + 1,) * 2)
_RING_KERNEL = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * _RING + 1,) * 2)
_LUTS: dict[tuple[ColourClass, ...], tuple[np.ndarray, np.ndarray]] = {}


def _tables(classes: tuple[ColourClass, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Per-channel bit tables ``(3, 256)`` uint64 (bit k of ``[c, v]`` set iff class k's box
    holds value v in channel c, the bounds of ``ColourClass.mask``) and the minimum areas."""
    cached = _LUTS.get(classes)
    if cached is not None:
        return cached
    if len(classes) > blobs.MAX_CLASSES:
        raise ValueError(f"classes: at most {blobs.MAX_CLASSES} colour classes, got {len(classes)}")
    luts = np.zeros((3, 256), np.uint64)
    values = np.arange(256)
    for k, cls in enumerate(classes):
        for c, (lo, hi) in enumerate((cls.y, cls.u, cls.v)):
            luts[c, (values >= np.ceil(lo)) & (values <= np.floor(hi))] |= np.uint64(1 << k)
    areas = np.array([c.min_area for c in classes], np.int64)
    return _LUTS.setdefault(classes, (luts, areas))


def _pad(scale: float) -> int:
    """Image pixels around a component's box that hold its margin and ring at ``scale``: the
    reference kernels reach ``_MARGIN + _RING`` reference pixels, plus the one reference pixel
    the box's edge may start inside."""
    if scale == 1.0:
        return _MARGIN + _RING
    return int(np.ceil((_MARGIN + _RING + 1) * scale))


TWIN_FRAMES = 200
"""Image frames up to which markers are found by the kernel's numpy twin (the same positions,
``vision.blobs_numpy``) unless the kernel is loaded already: for a short log numba's import and
the kernel's loading (~0.7 s of CPU; ~20 s to compile it on a cold cache) cost more than the
twin's extra few ms per frame."""


def kernel_pays(frames: int) -> bool:
    """Whether ``frames`` image frames are worth ``detect_markers(compiled=True)``: more than
    ``TWIN_FRAMES``, or the kernel is loaded in this process already."""
    return frames > TWIN_FRAMES or blobs.loaded()


def detect_markers(
    image_rgb: np.ndarray,
    classes: tuple[ColourClass, ...] = DEFAULT_MARKER_CLASSES,
    *,
    compiled: bool = True,
) -> np.ndarray:
    """Raw-pixel positions ``(m, 2)`` of the markers of ``classes`` in one RGB frame; NaN if absent.

    The largest connected component (8-connected) of each class with at least ``min_area``
    pixels is the marker. All classes are found in one compiled pass over the frame (per-channel
    lookup tables), components are labelled only inside each class's bounding box: see
    ``tpi_logs.vision.blobs``. ``compiled=False`` runs its numpy twin instead
    (``blobs_numpy``: the same positions, bit for bit; ~5x the kernel's time per frame, but
    neither numba's import nor the kernel's loading, ~0.7 s of CPU, which a few frames do not
    repay).
    Sizes (margins, ``min_area``) are reference pixels, scaled to the image (``vision.units``).
    """
    image_rgb = np.asarray(image_rgb)
    if image_rgb.ndim != 3 or image_rgb.shape[2] != 3 or image_rgb.dtype != np.uint8:
        raise ValueError(
            f"expected an RGB uint8 image (H, W, 3), got {image_rgb.dtype} {image_rgb.shape}"
        )
    image_rgb = np.ascontiguousarray(image_rgb)
    if image_rgb.flags.writeable:  # numba compiles per writability: frames read from logs are not
        image_rgb = image_rgb.view()
        image_rgb.flags.writeable = False
    luts, areas = _tables(tuple(classes))
    scale = pixel_scale(image_rgb.shape[1], image_rgb.shape[0])
    if scale != 1.0:
        areas = np.ceil(areas * scale**2).astype(np.int64)
    detect = blobs.detect if compiled else blobs_numpy.detect
    return detect(
        image_rgb, luts, areas, _RGB_TO_YUV, _YUV_WEIGHTS, _SUPPORT_KERNEL, _RING_KERNEL,
        _pad(scale), _FULL_PERCENTILE, float(scale),
    )  # fmt: skip


@dataclass(frozen=True)
class Gap:
    """A run of frames ``[start, stop)`` where a marker was not found."""

    marker: str
    start: int
    stop: int
    filled: bool

    @property
    def length(self) -> int:
        """Number of missing frames."""
        return self.stop - self.start


def runs(missing: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` runs of True in a 1-D boolean array."""
    edges = np.diff(np.concatenate([[0], missing.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def fill_gaps(
    track: np.ndarray,
    max_gap: int,
    names: tuple[str, ...] = MARKERS,
    times: np.ndarray | None = None,
) -> tuple[np.ndarray, list[Gap]]:
    """Interpolate gaps of at most ``max_gap`` frames in a ``(p, m, 2)`` track; report every gap.

    Interior gaps are filled linearly between the frames around them, over the frames' ``times``
    (p,) if given (a dropped frame is a longer step), else their indices; a gap at the start or the
    end (the arm is at rest there) takes the nearest found position. Longer gaps stay NaN and are
    reported with ``filled=False``. A marker that is never found raises ``TpiError`` naming it.
    """
    track = np.asarray(track, dtype=np.float64)
    if track.ndim != 3 or track.shape[2] != 2 or track.shape[1] != len(names):
        raise ValueError(f"expected a (p, {len(names)}, 2) track, got {track.shape}")
    missing = ~np.isfinite(track).all(axis=2)
    never = [names[j] for j in range(track.shape[1]) if missing[:, j].all()]
    if never:
        raise TpiError(f"marker never found: {', '.join(never)}")
    filled = track.copy()
    gaps: list[Gap] = []
    frames = np.arange(track.shape[0]) if times is None else np.asarray(times, np.float64)
    for j, name in enumerate(names):
        seen = ~missing[:, j]
        for start, stop in runs(missing[:, j]):
            short = stop - start <= max_gap
            gaps.append(Gap(name, int(start), int(stop), short))
            if short:
                for d in range(2):
                    filled[start:stop, j, d] = np.interp(
                        frames[start:stop], frames[seen], track[seen, j, d]
                    )
    return filled, gaps


@dataclass(frozen=True)
class Patch:
    """A dark patch in a raw image: centroid (raw px), area (px) and equivalent diameter (px)."""

    centre: np.ndarray
    area: int
    diameter: float


def detect_patch(
    image_rgb: np.ndarray,
    *,
    max_y: float = 50.0,
    max_chroma: float = 20.0,
    min_area: int = 40,
    min_fill: float = 0.6,
    max_aspect: float = 3.0,
    min_contrast: float = 40.0,
) -> Patch | None:
    """The largest dark, compact component lying on a plain surface (the waypoint patch), or None.

    Dark: Y <= ``max_y`` and |U - 128|, |V - 128| <= ``max_chroma``; large: ``min_area`` px;
    compact: it fills ``min_fill`` of its bounding box whose sides differ by < ``max_aspect``;
    on a plain surface (the table, not a textured poster or object): clear of the image border,
    and 80 % of a 3 px ring 2 px out from it within 15 grey levels of the ring's median
    luminance, which is at least ``min_contrast`` above ``max_y``. Sizes are reference
    pixels (areas their square), scaled to the image (``vision.units``).
    """
    yuv = cv2.cvtColor(np.asarray(image_rgb), cv2.COLOR_RGB2YUV)
    mask = cv2.inRange(
        yuv,
        np.array([0, 128 - max_chroma, 128 - max_chroma]),
        np.array([max_y, 128 + max_chroma, 128 + max_chroma]),
    )
    height, width = mask.shape
    opening = odd_kernel(3, width, height)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((opening, opening), np.uint8))
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    least_area = min_area * pixel_scale(width, height) ** 2
    edge, outer = odd_kernel(5, width, height), odd_kernel(11, width, height)
    edge_kernel, ring_kernel = np.ones((edge, edge), np.uint8), np.ones((outer, outer), np.uint8)
    best: Patch | None = None
    for i in range(1, n):
        x, y, w, h, area = (int(v) for v in stats[i])
        compact = area >= min_fill * w * h and max(w, h) < max_aspect * min(w, h)
        inside = x > 0 and y > 0 and x + w < width and y + h < height
        if (
            area < least_area
            or not compact
            or not inside
            or (best is not None and area <= best.area)
        ):
            continue
        component = (labels == i).astype(np.uint8)
        edge = cv2.dilate(component, edge_kernel)  # the anti-aliased border is not the surface
        ring = (cv2.dilate(component, ring_kernel) > 0) & (edge == 0)
        luma = yuv[..., 0][ring].astype(np.float64)
        level = float(blobs_numpy._median(luma[:, None])[0])  # np.median's, no numpy.ma
        plain = float(np.mean(np.abs(luma - level) < 15.0)) >= 0.8
        if plain and level >= max_y + min_contrast:
            best = Patch(centroids[i].astype(np.float64), area, float(np.sqrt(4 * area / np.pi)))
    return best
