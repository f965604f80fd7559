"""Compiled twins of two small loops of template scoring: near-twin pairs and layout pairs.

A study scores every template against every task, ~10⁴ correspondences, and each one runs
``correspond.distinct_pairs`` and ``select._layout_pairs``: a few dozen points each, where
numpy's per-call overhead is most of the cost. ``distinct_mask`` and ``layout_rows`` do the same
arithmetic in the same order on IEEE doubles (differences squared and summed in order, square
roots, first-of-equal argmax, means summed in order), so they decide exactly as the numpy code
does; tests/imitation/test_select_reuse.py holds them to it. The callers use them once they are
compiled (``tpi_logs.compiled.ready``) and the numpy code until then.
"""

from __future__ import annotations

import math

import numpy as np

from tpi_logs.compiled import compiled, on_warm_up


@compiled(defer=True)
def distinct_mask(template_points, task_points, tol):  # pragma: no cover - compiled
    """``correspond.distinct_pairs``: keep each pair unless its template or task point is
    within ``tol`` of a kept pair's (earlier pairs first)."""
    n = template_points.shape[0]
    keep = np.zeros(n, np.bool_)
    kept = np.empty(n, np.int64)
    count = 0
    for row in range(n):
        near = False
        for m in range(count):
            k = kept[m]
            if distance(template_points, row, k) < tol or distance(task_points, row, k) < tol:
                near = True
                break
        if not near:
            kept[count] = row
            count += 1
            keep[row] = True
    return keep


@compiled(defer=True)
def distance(points, i, j):  # pragma: no cover - compiled
    """|points[i] - points[j]|, summed over the coordinates in order as numpy's norm does."""
    total = -0.0
    for c in range(points.shape[1]):
        gap = points[i, c] - points[j, c]
        total += gap * gap
    return math.sqrt(total)


@compiled(defer=True)
def layout_rows(template_index, roles, points, per_role):  # pragma: no cover - compiled
    """``select._layout_pairs``'s rows: the start pairs (``template_index`` < 0) in order, then
    for each feature role, ascending, up to ``per_role`` of its pairs by farthest-point
    sampling of their ``points`` from the centroid (``select._spread``)."""
    k = template_index.shape[0]
    rows = np.empty(k, np.int64)
    count = 0
    seen = np.zeros(256, np.bool_)
    for i in range(k):
        if template_index[i] < 0:
            rows[count] = i
            count += 1
        else:
            seen[roles[i]] = True
    group = np.empty(k, np.int64)
    for role in range(256):
        if not seen[role]:
            continue
        size = 0
        for i in range(k):
            if template_index[i] >= 0 and roles[i] == role:
                group[size] = i
                size += 1
        count = spread(points, group[:size], per_role, rows, count)
    return rows[:count]


@compiled(defer=True)
def spread(points, group, wanted, rows, count):  # pragma: no cover - compiled
    """Append to ``rows`` (from ``count``) up to ``wanted`` of ``group``'s rows of ``points``,
    farthest from the centroid first, then each farthest from those chosen; the new count."""
    size, dim = group.shape[0], points.shape[1]
    centre = np.empty(dim)
    for c in range(dim):
        total = points[group[0], c]
        for i in range(1, size):
            total += points[group[i], c]
        centre[c] = total / size
    best, far = 0, -1.0
    for i in range(size):
        total = -0.0
        for c in range(dim):
            gap = points[group[i], c] - centre[c]
            total += gap * gap
        d = math.sqrt(total)
        if d > far or i == 0:
            best, far = i, d
    rows[count] = group[best]
    count += 1
    take = min(wanted, size)
    if take > 1:
        gap = np.empty(size)
        for i in range(size):
            gap[i] = distance(points, group[i], group[best])
        for _ in range(take - 1):
            best, far = 0, gap[0]
            for i in range(1, size):
                if gap[i] > far:
                    best, far = i, gap[i]
            rows[count] = group[best]
            count += 1
            for i in range(size):
                d = distance(points, group[i], group[best])
                if d < gap[i]:
                    gap[i] = d
    return count


def _warm_up() -> None:
    """Compile (or load from numba's cache) the kernels on three pairs."""
    points = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    distinct_mask(points, points, 1.0)
    layout_rows(np.array([-1, 0, 1], np.int64), np.array([3, 1, 1], np.uint8), points, 4)


on_warm_up(_warm_up)
