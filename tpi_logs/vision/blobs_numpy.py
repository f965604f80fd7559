"""``blobs.detect`` as numpy and OpenCV calls: the same marker positions, bit for bit, no numba.

For a process that looks at a few frames only (``tpi-logs plan`` reading a short task log),
importing numba and loading the compiled kernel from its cache cost more CPU (~0.7 s) than
the frames themselves; this twin costs a few ms per 320x240 frame instead of the kernel's
one. It follows the kernel step for step: OpenCV's ``COLOR_RGB2YUV`` and the same per-channel
bit tables give each pixel its classes; ``cv2.connectedComponentsWithStats`` (8-connected)
gives each class's components, the largest wins and a tie goes to the component whose first
2x2 block comes first in raster order (the kernel's rule); the centroid takes the kernel's
arithmetic in the kernel's order (elementwise products in the same sequence, sums as
``np.cumsum``, which adds in raster order as the kernel's loops do; median and linear
percentile are numpy's in both). tests/vision/test_blobs.py holds the two equal.
"""

from __future__ import annotations

import cv2
import numpy as np


def detect(
    rgb: np.ndarray,
    luts: np.ndarray,
    min_area: np.ndarray,
    to_yuv: np.ndarray,
    weights: np.ndarray,
    support_kernel: np.ndarray,
    ring_kernel: np.ndarray,
    pad: int,
    full_percentile: float,
    scale: float,
) -> np.ndarray:
    """``blobs.detect``: marker positions ``(m, 2)`` (NaN if absent), same arguments."""
    height, width = rgb.shape[0], rgb.shape[1]
    out = np.full((min_area.size, 2), np.nan)
    bits = _class_bits(rgb, luts, min_area.size)
    ys, xs = np.divmod(np.flatnonzero(bits), width)  # the few class pixels, raster order
    if not len(ys):
        return out
    found = bits[ys, xs]
    for k in range(min_area.size):
        bit = found.dtype.type(1 << k)
        mine = (found & bit) != 0
        if not mine.any():
            continue
        # components of the class's pixels, labelled inside their bounding box only
        ky, kx = ys[mine], xs[mine]
        y0, x0 = int(ky.min()), int(kx.min())
        mask = np.zeros((int(ky.max()) - y0 + 1, int(kx.max()) - x0 + 1), np.uint8)
        mask[ky - y0, kx - x0] = 1
        _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        areas = stats[1:, cv2.CC_STAT_AREA]
        best_area = int(areas.max())
        if best_area < max(int(min_area[k]), 1):
            continue
        of = labels[ky - y0, kx - x0]
        best = _first_block(of, ky, kx, np.flatnonzero(areas == best_area) + 1, width)
        x, y, w, h = (int(v) for v in stats[best, :4])
        xa, ya = max(x + x0 - pad, 0), max(y + y0 - pad, 0)
        xb, yb = min(x + x0 + w + pad, width), min(y + y0 + h + pad, height)
        core = np.zeros((yb - ya, xb - xa), np.uint8)
        core[ky[of == best] - ya, kx[of == best] - xa] = 1
        foreign = (bits[ya:yb, xa:xb] & ~bit) != 0
        out[k] = _centroid(
            rgb, core, foreign, xa, ya, to_yuv, weights, support_kernel, ring_kernel,
            full_percentile, scale,
        )  # fmt: skip
    return out


def _class_bits(rgb: np.ndarray, luts: np.ndarray, m: int) -> np.ndarray:
    """``(H, W)`` class bits of each pixel (bit k: class k), in the narrowest unsigned type:
    OpenCV's YUV, then the three per-channel tables ANDed (``blobs.class_bits``)."""
    yuv = cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV)
    if m <= 8:  # a one-channel table per plane (OpenCV's three-channel LUT is slower)
        tables = luts.astype(np.uint8)
        y, u, v = (cv2.LUT(plane, tables[c]) for c, plane in enumerate(cv2.split(yuv)))
        return cv2.bitwise_and(cv2.bitwise_and(y, u), v)
    dtype = np.uint16 if m <= 16 else np.uint32 if m <= 32 else np.uint64
    tables = luts.astype(dtype)
    return (
        np.take(tables[0], yuv[..., 0]) & np.take(tables[1], yuv[..., 1])
        & np.take(tables[2], yuv[..., 2])
    )  # fmt: skip


def _first_block(
    of: np.ndarray, ys: np.ndarray, xs: np.ndarray, tied: np.ndarray, width: int
) -> int:
    """Of the components ``tied`` (labels; ``of`` is the label of each class pixel at ``ys``,
    ``xs``), the one whose first 2x2 block comes first in raster order of blocks: the
    kernel's tie rule, whatever order OpenCV numbers them in."""
    if len(tied) == 1:
        return int(tied[0])
    block = (ys // 2) * width + xs // 2
    keys = [int(block[of == t].min()) for t in tied]
    return int(tied[int(np.argmin(keys))])


def _dilate(mask: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """``blobs._dilate``: binary dilation by a symmetric kernel, nothing outside the mask."""
    return cv2.dilate(mask, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)


def _on_reference_grid(
    core: np.ndarray, xa: int, ya: int, scale: float, support_kernel: np.ndarray,
    ring_kernel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """``blobs._on_reference_grid``: support and outer edge of a crop, grown on the reference
    grid and read back through the same pixel map."""
    h, w = core.shape
    jx = np.floor((xa + np.arange(w) + 0.5) / scale).astype(np.int64)
    jy = np.floor((ya + np.arange(h) + 0.5) / scale).astype(np.int64)
    jx -= jx[0]
    jy -= jy[0]
    grid = np.zeros((jy[-1] + 1, jx[-1] + 1), np.uint8)
    ys, xs = np.nonzero(core)
    grid[jy[ys], jx[xs]] = 1
    grid_support = _dilate(grid, support_kernel)
    grid_outer = _dilate(grid_support, ring_kernel)
    return grid_support[jy[:, None], jx[None, :]], grid_outer[jy[:, None], jx[None, :]]


def _median(values: np.ndarray) -> np.ndarray:
    """numpy's median of each column of ``values`` (n, c) (``blobs._median``), by partition."""
    n = len(values)
    k = n // 2
    if n % 2:
        return np.partition(values, k, axis=0)[k]
    part = np.partition(values, (k - 1, k), axis=0)
    return (part[k - 1] + part[k]) / 2.0


def _percentile(values: np.ndarray, q: float) -> float:
    """numpy's default (linear) percentile of a 1-D array (``blobs._percentile``), by
    partition: the same index and interpolation formula."""
    index = (values.size - 1) * (q / 100.0)
    lo = int(np.floor(index))
    hi = min(lo + 1, values.size - 1)
    part = np.partition(values, (lo, hi) if hi != lo else lo)
    a, b, t = float(part[lo]), float(part[hi]), index - lo
    if t >= 0.5:
        return b - (b - a) * (1.0 - t)
    return a + (b - a) * t


def _centroid(
    rgb: np.ndarray,
    core: np.ndarray,
    foreign: np.ndarray,
    xa: int,
    ya: int,
    to_yuv: np.ndarray,
    weights: np.ndarray,
    support_kernel: np.ndarray,
    ring_kernel: np.ndarray,
    full_percentile: float,
    scale: float,
) -> tuple[float, float]:
    """``blobs._centroid``: the coverage-weighted centroid of a component's crop."""
    h, w = core.shape
    crop = rgb[ya : ya + h, xa : xa + w].astype(np.float64)
    value = 0.0 + crop[..., 0:1] * to_yuv[:, 0]  # (h, w, 3): the three channels side by side
    value = value + crop[..., 1:2] * to_yuv[:, 1]
    value = value + crop[..., 2:3] * to_yuv[:, 2]
    value[..., 1:] += 128.0
    patch = value * weights
    if scale == 1.0:
        support = _dilate(core, support_kernel)
        outer = _dilate(support, ring_kernel)
    else:
        support, outer = _on_reference_grid(core, xa, ya, scale, support_kernel, ring_kernel)
    is_core, is_support, is_foreign = core != 0, support != 0, foreign
    n_core = int(is_core.sum())
    inner = patch[is_core]  # (n_core, 3), raster order
    marker = np.cumsum(inner, axis=0)[-1] / n_core
    ring = patch[~is_core & (outer != 0) & ~is_support & ~is_foreign]
    background = _median(ring) if len(ring) else np.zeros(3)
    direction = marker - background
    norm = direction[0] * direction[0] + direction[1] * direction[1] + direction[2] * direction[2]
    if norm < 1e-6:
        alpha = is_core.astype(np.float64)
    else:
        a = 0.0 + (patch[..., 0] - background[0]) * direction[0]
        a = a + (patch[..., 1] - background[1]) * direction[1]
        a = a + (patch[..., 2] - background[2]) * direction[2]
        alpha = a / norm
        full = _percentile(alpha[is_core], full_percentile)
        with np.errstate(divide="ignore", invalid="ignore"):
            alpha = np.minimum(np.maximum(alpha / full, 0.0), 1.0)
        alpha[~is_support | (is_foreign & ~is_core)] = 0.0
    xs = np.arange(xa, xa + w, dtype=np.float64)[None, :]
    ys = np.arange(ya, ya + h, dtype=np.float64)[:, None]
    sums = np.stack([alpha, alpha * xs, alpha * ys]).reshape(3, -1)
    total, sx, sy = np.cumsum(sums, axis=1)[:, -1]  # rows added in raster order, as the kernel
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.float64(sx) / total, np.float64(sy) / total
