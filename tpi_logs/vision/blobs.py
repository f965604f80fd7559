"""The compiled marker kernel behind ``markers.detect_markers``: every colour class of a frame in
one pass, then each class's largest component and its coverage-weighted centroid.

Each pixel's class bits are the AND of three per-channel lookup tables (bit k of ``luts[c, v]``
set iff class k's box holds value v in channel c) over its YUV (OpenCV's integer
``COLOR_RGB2YUV``, bit for bit). Tables that are boxes (``markers._tables`` makes them so), up
to 8 classes, are applied as range tests on the frame's Y, U and V planes, in loops the
compiler vectorises; other tables pixel by pixel. The few pixels of any class are kept. Components
are grown over those pixels alone (8-connected), never over the frame; the largest wins, ties
going to the component OpenCV's ``connectedComponentsWithStats`` numbers first (its 2x2-block
scan: the earliest block in raster order). The centroid follows ``markers``' module docstring
step by step, with numpy's orders where they are cheap to keep (column means, median and
linear percentile as exact order statistics, by quickselect); the margin and ring dilations
run on one bit word per crop row; sums and dot products run in plain order, so positions agree
with the same arithmetic written as numpy calls to about 1e-12 px.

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
def _yuv_planes(flat: np.ndarray, npx: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Y, U, V ``(npx,)`` uint8 of ``npx`` interleaved RGB pixels: ``_bits``' arithmetic, in
    int32 lanes the compiler vectorises (Y needs no clamp: its weights sum to 2^14)."""
    ys = np.empty(npx, np.uint8)
    us = np.empty(npx, np.uint8)
    vs = np.empty(npx, np.uint8)
    for i in range(npx):
        r, g, b = np.int32(flat[3 * i]), np.int32(flat[3 * i + 1]), np.int32(flat[3 * i + 2])
        y = (r * 4899 + g * 9617 + b * 1868 + 8192) >> 14
        v = ((r - y) * 14369 + 2105344) >> 14
        u = ((b - y) * 8061 + 2105344) >> 14
        ys[i] = y
        us[i] = min(max(u, 0), 255)
        vs[i] = min(max(v, 0), 255)
    return ys, us, vs


@compiled(defer=True)
def _boxes(luts: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """Each class's ``[lo, hi]`` value range per channel ``(m, 3)`` (``lo > hi`` where a channel
    admits no value) and whether every class's table is that one range in every channel (what
    ``markers._tables`` makes of a box)."""
    lo = np.ones((m, 3), np.uint8)
    hi = np.zeros((m, 3), np.uint8)
    runs = True
    for k in range(m):
        bit = np.uint64(1) << np.uint64(k)
        for c in range(3):
            first, last = -1, -1
            for value in range(256):
                if luts[c, value] & bit:
                    if first < 0:
                        first = value
                    last = value
            if first < 0:
                continue
            lo[k, c], hi[k, c] = first, last
            for value in range(first, last + 1):
                if not luts[c, value] & bit:
                    runs = False
    return lo, hi, runs


@compiled(defer=True)
def _class_pixels(
    rgb: np.ndarray, luts: np.ndarray, m: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The pixels of an RGB frame that belong to any of the ``m`` classes: their flat indices
    in raster order, their class bits, and each pixel's ``1 +`` place in that list (0 for none),
    with the count.

    Up to 8 classes whose tables are ranges (boxes) are tested on the YUV planes box by box, in
    loops the compiler vectorises; otherwise each pixel goes through ``_bits``' tables. Both
    give the tables' bits exactly."""
    height, width = rgb.shape[0], rgb.shape[1]
    npx = height * width
    where = np.empty(npx, np.int64)
    bits = np.empty(npx, np.uint64)
    slot = np.zeros(npx, np.int32)
    n = 0
    lo, hi, runs = _boxes(luts, m)
    flat = np.ascontiguousarray(rgb).reshape(-1)
    if m <= 8 and runs:
        ys, us, vs = _yuv_planes(flat, npx)
        dense = np.zeros(npx, np.uint8)
        for k in range(m):
            bit = np.uint8(1 << k)
            y0, y1, u0, u1, v0, v1 = lo[k, 0], hi[k, 0], lo[k, 1], hi[k, 1], lo[k, 2], hi[k, 2]
            for i in range(npx):
                y, u, v = ys[i], us[i], vs[i]
                inside = (y >= y0) & (y <= y1) & (u >= u0) & (u <= u1) & (v >= v0) & (v <= v1)
                dense[i] |= bit if inside else np.uint8(0)
        whole = npx - npx % 8
        words = dense[:whole].view(np.uint64)
        for w in range(words.size + 1):
            if w < words.size and not words[w]:
                continue
            for i in range(8 * w, min(8 * w + 8, npx)):
                if dense[i]:
                    where[n] = i
                    bits[n] = dense[i]
                    n += 1
                    slot[i] = n
        return where, bits, slot, n
    for i in range(npx):
        b = _bits(np.int64(flat[3 * i]), np.int64(flat[3 * i + 1]), np.int64(flat[3 * i + 2]), luts)
        if b:
            where[n] = i
            bits[n] = b
            n += 1
            slot[i] = n
    return where, bits, slot, n


@compiled(defer=True)
def class_bits(rgb: np.ndarray, luts: np.ndarray) -> np.ndarray:
    """``(H, W)`` uint64 class bits of an RGB frame ``(H, W, 3)`` uint8 (see the module text),
    through ``detect``'s own pass (``_class_pixels``)."""
    height, width = rgb.shape[0], rgb.shape[1]
    used = np.uint64(0)
    for c in range(3):
        for value in range(256):
            used |= luts[c, value]
    m = np.int64(0)  # not the literal 0, for which numba would compile _class_pixels once more
    for k in range(64):
        if used & (np.uint64(1) << np.uint64(k)):
            m = k + 1
    where, bits, _, n = _class_pixels(rgb, luts, m)
    out = np.zeros(height * width, np.uint64)
    for i in range(n):
        out[where[i]] = bits[i]
    return out.reshape((height, width))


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
        _sift(values, np.int64(0), end - 1)  # not the literal 0: one specialisation of _sift


@compiled(defer=True)
def _select(values: np.ndarray, k: int) -> None:
    """Reorder ``values`` in place so that ``values[k]`` is its k-th smallest, none after it
    smaller and none before it larger (quickselect, median-of-three pivots; a range that does
    not shrink fast enough is heapsorted, so the time stays O(n log n) at worst)."""
    lo, hi = 0, values.size - 1
    rounds = 0
    while hi > lo:
        rounds += 1
        if rounds > 64:
            _sort(values[lo : hi + 1])
            return
        mid = (lo + hi) // 2
        a, b, c = values[lo], values[mid], values[hi]
        pivot = max(min(a, b), min(max(a, b), c))
        i, j = lo, hi
        while i <= j:
            while values[i] < pivot:
                i += 1
            while values[j] > pivot:
                j -= 1
            if i <= j:
                values[i], values[j] = values[j], values[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            return


@compiled(defer=True)
def _smallest(values: np.ndarray, start: int) -> float:
    """The smallest of ``values[start:]``."""
    best = values[start]
    for i in range(start + 1, values.size):
        best = min(best, values[i])
    return best


@compiled(defer=True)
def _median(values: np.ndarray) -> float:
    """numpy's median of a 1-D array (reordered in place): the middle order statistics by
    ``_select``, numpy's mean of the two for an even count."""
    n = values.size
    k = n // 2
    _select(values, k)
    if n % 2:
        return values[k]
    below = values[0]
    for i in range(1, k):
        below = max(below, values[i])
    return (below + values[k]) / 2.0


@compiled(defer=True)
def _percentile(values: np.ndarray, q: float) -> float:
    """numpy's default (linear) percentile of a 1-D array (reordered in place), its
    interpolation formula included; the two order statistics by ``_select``."""
    index = (values.size - 1) * (q / 100.0)
    lo = int(np.floor(index))
    hi = min(lo + 1, values.size - 1)
    _select(values, lo)
    a = values[lo]
    b = _smallest(values, hi) if hi != lo else a
    t = index - lo
    if t >= 0.5:
        return b - (b - a) * (1.0 - t)
    return a + (b - a) * t


@compiled(defer=True)
def _dilate(mask: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Binary dilation by an odd kernel, pixels outside the mask ignored (cv2.dilate):
    ``out[y, x]`` is set iff ``mask[y - dy + ry, x - dx + rx]`` is for some set
    ``kernel[dy, dx]``. A mask up to 64 pixels wide is dilated as one bit word per row
    (shifted and ORed per kernel cell), a wider one (or kernel) cell by cell."""
    h, w = mask.shape
    kh, kw = kernel.shape
    if w > 64 or kw > 64:
        return _dilate_cells(mask, kernel)
    ry, rx = kh // 2, kw // 2
    one = np.uint64(1)
    rows = np.zeros(h, np.uint64)
    for y in range(h):
        word = np.uint64(0)
        for x in range(w):
            if mask[y, x]:
                word |= one << np.uint64(x)
        rows[y] = word
    keep = ~np.uint64(0) if w == 64 else (one << np.uint64(w)) - one
    grown = np.zeros(h, np.uint64)
    for dy in range(kh):
        source = dy - ry
        for y in range(max(source, 0), min(h + source, h)):
            word = rows[y - source]
            if not word:
                continue
            spread = np.uint64(0)
            for dx in range(kw):
                if kernel[dy, dx]:
                    shift = dx - rx
                    if shift >= 0:
                        spread |= word << np.uint64(shift)
                    else:
                        spread |= word >> np.uint64(-shift)
            grown[y] |= spread & keep
    out = np.empty_like(mask)
    for y in range(h):
        word = grown[y]
        for x in range(w):
            out[y, x] = (word >> np.uint64(x)) & one
    return out


@compiled(defer=True)
def _dilate_cells(mask: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """``_dilate`` for any kernel, cell by cell."""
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
    ring = np.empty((3, h * w))
    for y in range(h):
        for x in range(w):
            if core[y, x]:
                n_core += 1
                for c in range(3):
                    marker[c] += patch[y, x, c]
            elif outer[y, x] and not support[y, x] and not foreign[y, x]:
                for c in range(3):
                    ring[c, n_ring] = patch[y, x, c]
                n_ring += 1
    marker /= n_core
    background = np.zeros(3)
    if n_ring:
        for c in range(3):
            background[c] = _median(ring[c, :n_ring])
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
    where, bits, slot, n = _class_pixels(rgb, luts, m)  # raster order; slot: 1 + place, or 0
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
