"""The compiled marker kernel behind ``markers.detect_markers``: every colour class of a frame in
one pass, then each class's largest component and its coverage-weighted centroid.

One pass over the RGB frame converts each pixel to YUV (OpenCV's integer ``COLOR_RGB2YUV``,
bit for bit) and ANDs three per-channel lookup tables (bit k of ``luts[c, v]`` set iff class k's
box holds value v in channel c), keeping the few pixels that belong to any class. Components
are grown over those pixels alone (8-connected), never over the frame; the largest wins, ties
going to the component OpenCV's ``connectedComponentsWithStats`` numbers first (its 2x2-block
scan: the earliest block in raster order). The centroid follows ``markers``' module docstring
step by step, with numpy's orders where they are cheap to keep (column means, median, linear
percentile); sums and dot products run in plain order, so positions agree with the same
arithmetic written as numpy calls to about 1e-12 px.

The kernels are made on first use (numba is not imported before): ``blobs_numpy.detect`` is the
same detection as numpy and OpenCV calls, the same bits, for a process that looks at a few
frames only.
"""

from __future__ import annotations

import numpy as np

from tpi_logs.compiled import Deferred, compiled

MAX_CLASSES = 64
"""Colour classes one frame pass can tell apart (bits of a uint64)."""


def loaded() -> bool:
    """True once this process has made the kernels (imported numba, loaded or compiled them)."""
    return not isinstance(detect, Deferred)


@compiled(defer=True, inline="always")
def _bits(r: int, g: int, b: int, luts: np.ndarray) -> np.uint64:
    """Class bits of one RGB pixel: OpenCV's 8-bit ``RGB2YUV`` (14-bit fixed point), then the
    three tables."""
    y = (r * 4899 + g * 9617 + b * 1868 + 8192) >> 14
    v = ((r - y) * 14369 + 2105344) >> 14  # 2105344 = (128 << 14) + (1 << 13)
    u = ((b - y) * 8061 + 2105344) >> 14
    y, u, v = min(max(y, 0), 255), min(max(u, 0), 255), min(max(v, 0), 255)
    return luts[0, y] & luts[1, u] & luts[2, v]


@compiled(defer=True)
def class_bits(rgb: np.ndarray, luts: np.ndarray) -> np.ndarray:
    """``(H, W)`` uint64 class bits of an RGB frame ``(H, W, 3)`` uint8 (see the module text)."""
    height, width = rgb.shape[0], rgb.shape[1]
    out = np.empty((height, width), np.uint64)
    for y in range(height):
        for x in range(width):
            out[y, x] = _bits(np.int64(rgb[y, x, 0]), np.int64(rgb[y, x, 1]),
                              np.int64(rgb[y, x, 2]), luts)  # fmt: skip
    return out


@compiled(defer=True)
def _sift(values: np.ndarray, root: int, end: int) -> None:
    while 2 * root + 1 <= end:
        child = 2 * root + 1
        if child < end and values[child] < values[child + 1]:
            child += 1
        if values[root] >= values[child]:
            return
        values[root], values[child] = values[child], values[root]
        root = child


@compiled(defer=True)
def _sort(values: np.ndarray) -> None:
    """Sort ``values`` in place (heapsort: a few lines for numba to compile; ``np.sort`` takes
    seconds)."""
    n = values.size
    for start in range(n // 2 - 1, -1, -1):
        _sift(values, start, n - 1)
    for end in range(n - 1, 0, -1):
        values[0], values[end] = values[end], values[0]
        _sift(values, 0, end - 1)


@compiled(defer=True)
def _median(values: np.ndarray) -> float:
    """numpy's median of a 1-D array (sorted in place)."""
    _sort(values)
    n = values.size
    if n % 2:
        return values[n // 2]
    return (values[n // 2 - 1] + values[n // 2]) / 2.0


@compiled(defer=True)
def _percentile(values: np.ndarray, q: float) -> float:
    """numpy's default (linear) percentile of a 1-D array (sorted in place), its interpolation
    formula included."""
    _sort(values)
    index = (values.size - 1) * (q / 100.0)
    lo = int(np.floor(index))
    hi = min(lo + 1, values.size - 1)
    a, b, t = values[lo], values[hi], index - lo
    if t >= 0.5:
        return b - (b - a) * (1.0 - t)
    return a + (b - a) * t


@compiled(defer=True)
def _dilate(mask: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Binary dilation by a symmetric odd kernel, pixels outside the mask ignored (cv2.dilate)."""
    h, w = mask.shape
    kh, kw = kernel.shape
    ry, rx = kh // 2, kw // 2
    out = np.zeros_like(mask)
    for y in range(h):
        for x in range(w):
            if not mask[y, x]:
                continue
            for dy in range(kh):
                yy = y + dy - ry
                if yy < 0 or yy >= h:
                    continue
                for dx in range(kw):
                    xx = x + dx - rx
                    if kernel[dy, dx] and 0 <= xx < w:
                        out[yy, xx] = 1
    return out


@compiled(defer=True)
def _on_reference_grid(
    core: np.ndarray,
    xa: int,
    ya: int,
    scale: float,
    support_kernel: np.ndarray,
    ring_kernel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The support (core dilated by ``support_kernel``) and its outer edge (support dilated by
    ``ring_kernel``) of a crop at ``(xa, ya)``, both grown on the reference grid.

    Reference pixel ``j`` holds the image pixels whose centres ``x + 0.5`` lie in
    ``[j scale, (j + 1) scale)``; it is core if any of them is. Dilating there and reading back
    through the same map makes the margin the same piece of the scene at every resolution: an
    image enlarged k times (pixels repeated) has exactly the k-fold support of the original, and
    at ``scale`` 1 this is plain dilation of the image pixels.
    """
    h, w = core.shape
    jx = np.empty(w, np.int64)
    jy = np.empty(h, np.int64)
    for x in range(w):
        jx[x] = int(np.floor((xa + x + 0.5) / scale))
    for y in range(h):
        jy[y] = int(np.floor((ya + y + 0.5) / scale))
    jx0, jy0 = jx[0], jy[0]
    grid = np.zeros((jy[h - 1] - jy0 + 1, jx[w - 1] - jx0 + 1), np.uint8)
    for y in range(h):
        for x in range(w):
            if core[y, x]:
                grid[jy[y] - jy0, jx[x] - jx0] = 1
    grid_support = _dilate(grid, support_kernel)
    grid_outer = _dilate(grid_support, ring_kernel)
    support = np.empty_like(core)
    outer = np.empty_like(core)
    for y in range(h):
        for x in range(w):
            support[y, x] = grid_support[jy[y] - jy0, jx[x] - jx0]
            outer[y, x] = grid_outer[jy[y] - jy0, jx[x] - jx0]
    return support, outer


@compiled(defer=True)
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
    h, w = core.shape
    patch = np.empty((h, w, 3))
    for y in range(h):
        for x in range(w):
            for c in range(3):
                value = 0.0
                for j in range(3):
                    value += rgb[ya + y, xa + x, j] * to_yuv[c, j]
                if c:
                    value += 128.0
                patch[y, x, c] = value * weights[c]
    if scale == 1.0:
        support = _dilate(core, support_kernel)
        outer = _dilate(support, ring_kernel)
    else:
        support, outer = _on_reference_grid(core, xa, ya, scale, support_kernel, ring_kernel)
    n_core = 0
    n_ring = 0
    marker = np.zeros(3)
    ring = np.empty((h * w, 3))
    for y in range(h):
        for x in range(w):
            if core[y, x]:
                n_core += 1
                for c in range(3):
                    marker[c] += patch[y, x, c]
            elif outer[y, x] and not support[y, x] and not foreign[y, x]:
                for c in range(3):
                    ring[n_ring, c] = patch[y, x, c]
                n_ring += 1
    marker /= n_core
    background = np.zeros(3)
    if n_ring:
        for c in range(3):
            background[c] = _median(ring[:n_ring, c].copy())
    direction = marker - background
    norm = direction[0] * direction[0] + direction[1] * direction[1] + direction[2] * direction[2]
    alpha = np.zeros(h * w)
    if norm < 1e-6:
        for y in range(h):
            for x in range(w):
                alpha[y * w + x] = 1.0 if core[y, x] else 0.0
    else:
        inside = np.empty(n_core)
        k = 0
        for y in range(h):
            for x in range(w):
                a = 0.0
                for c in range(3):
                    a += (patch[y, x, c] - background[c]) * direction[c]
                alpha[y * w + x] = a / norm
                if core[y, x]:
                    inside[k] = a / norm
                    k += 1
        full = _percentile(inside, full_percentile)
        for y in range(h):
            for x in range(w):
                i = y * w + x
                if not support[y, x] or (foreign[y, x] and not core[y, x]):
                    alpha[i] = 0.0
                else:
                    alpha[i] = min(max(alpha[i] / full, 0.0), 1.0)
    total, sx, sy = 0.0, 0.0, 0.0
    for y in range(h):
        for x in range(w):
            a = alpha[y * w + x]
            total += a
            sx += a * (xa + x)
            sy += a * (ya + y)
    return sx / total, sy / total


@compiled(defer=True, error_model="numpy")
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
    """Marker positions ``(m, 2)`` (NaN if absent) of the ``m`` classes whose per-channel bit
    tables are ``luts`` (3, 256) uint64, in an RGB frame (H, W, 3) uint8.

    The kernels are in reference pixels, ``scale`` image pixels each (``_on_reference_grid``);
    ``pad`` (image px) must cover them."""
    height, width = rgb.shape[0], rgb.shape[1]
    m = min_area.size
    out = np.full((m, 2), np.nan)
    where = np.empty(height * width, np.int64)  # flat index of each class pixel, raster order
    bits = np.empty(height * width, np.uint64)
    slot = np.zeros(height * width, np.int32)  # 1 + its place in ``where``, 0 for no class
    n = 0
    for y in range(height):
        for x in range(width):
            b = _bits(np.int64(rgb[y, x, 0]), np.int64(rgb[y, x, 1]), np.int64(rgb[y, x, 2]), luts)
            if b:
                where[n] = y * width + x
                bits[n] = b
                n += 1
                slot[y * width + x] = n
    label = np.zeros(n, np.int32)
    stack = np.empty(n, np.int64)
    for k in range(m):
        bit = np.uint64(1) << np.uint64(k)
        label[:] = 0
        count, best, best_area, best_key = 0, 0, 0, 0
        for i in range(n):
            if not (bits[i] & bit) or label[i]:
                continue
            count += 1
            label[i] = count
            stack[0] = i
            top, area, key = 0, 0, 1 << 62
            while top >= 0:
                j = stack[top]
                top -= 1
                area += 1
                cy, cx = where[j] // width, where[j] % width
                key = min(key, (cy // 2) * width + cx // 2)  # OpenCV's label order: first block
                for ny in range(max(cy - 1, 0), min(cy + 2, height)):
                    for nx in range(max(cx - 1, 0), min(cx + 2, width)):
                        q = slot[ny * width + nx] - 1
                        if q >= 0 and bits[q] & bit and not label[q]:
                            label[q] = count
                            top += 1
                            stack[top] = q
            if area > best_area or (area == best_area and key < best_key):
                best, best_area, best_key = count, area, key
        if best_area < max(min_area[k], 1):
            continue
        bx0, by0, bx1, by1 = width, height, -1, -1
        for i in range(n):
            if label[i] == best:
                cy, cx = where[i] // width, where[i] % width
                bx0, by0 = min(bx0, cx), min(by0, cy)
                bx1, by1 = max(bx1, cx), max(by1, cy)
        xa, ya = max(bx0 - pad, 0), max(by0 - pad, 0)
        xb, yb = min(bx1 + 1 + pad, width), min(by1 + 1 + pad, height)
        core = np.zeros((yb - ya, xb - xa), np.uint8)
        foreign = np.zeros((yb - ya, xb - xa), np.bool_)
        for py in range(ya, yb):
            for px in range(xa, xb):
                q = slot[py * width + px] - 1
                if q >= 0:
                    core[py - ya, px - xa] = label[q] == best
                    foreign[py - ya, px - xa] = (bits[q] & ~bit) != 0
        cx, cy = _centroid(
            rgb, core, foreign, xa, ya, to_yuv, weights, support_kernel, ring_kernel,
            full_percentile, scale,
        )  # fmt: skip
        out[k, 0] = cx
        out[k, 1] = cy
    return out
