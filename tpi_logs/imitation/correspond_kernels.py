"""Compiled twins of small loops of template scoring: near-twin pairs, layout pairs, and a row's
descriptor matching and pair assembly (``correspond_row``).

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
    count = np.int64(0)  # not the literal 0, for which numba would compile spread once more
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


@compiled(defer=True)
def row_matches(distances, starts, ratio, mutual):  # pragma: no cover - compiled
    """``correspond._nearest`` then ``_Nearest.matches`` of one template group (the rows of
    ``distances``) against many task groups, task ``t`` the columns ``starts[t]:starts[t+1]``
    (each at least one): per task the kept (row, column in its block, distance) in ascending
    row order, flat, with ``counts`` per task, and the ratio and mutual rejections per task.

    Nearest: the first column of the least distance (``argmin``); second: the second-least
    value, ties included (``partition``), ``inf`` for a one-column block; mutual: the row is
    the first least row of its nearest column."""
    n = distances.shape[0]
    tasks = starts.shape[0] - 1
    rows = np.empty(n * tasks, np.int64)
    cols = np.empty(n * tasks, np.int64)
    dist = np.empty(n * tasks)
    counts = np.zeros(tasks, np.int64)
    ratio_rejected = np.zeros(tasks, np.int64)
    mutual_rejected = np.zeros(tasks, np.int64)
    total = 0
    for t in range(tasks):
        lo, hi = starts[t], starts[t + 1]
        passed_count = 0
        kept = 0
        for r in range(n):
            best = lo
            d1 = distances[r, lo]
            d2 = np.inf
            for c in range(lo + 1, hi):
                v = distances[r, c]
                if v < d1:
                    d2 = d1
                    d1 = v
                    best = c
                elif v < d2:
                    d2 = v
            if not (math.isfinite(d1) and d1 < ratio * d2):
                continue
            passed_count += 1
            if mutual:
                first = 0
                least = distances[0, best]
                for q in range(1, n):
                    if distances[q, best] < least:
                        least = distances[q, best]
                        first = q
                if first != r:
                    continue
            rows[total] = r
            cols[total] = best - lo
            dist[total] = distances[r, best]
            total += 1
            kept += 1
        counts[t] = kept
        ratio_rejected[t] = n - passed_count
        mutual_rejected[t] = passed_count - kept
    return rows[:total], cols[:total], dist[:total], counts, ratio_rejected, mutual_rejected


@compiled(defer=True)
def row_pairs(
    t_points, t_roles, t_index, k_points, k_index, k_starts, match_t, match_k, match_d,
    inlier, group_starts, groups_per_task, minimal, start_t, start_k, start_seen, tol,
):  # pragma: no cover - compiled  # fmt: skip
    """``correspond._assemble``'s pairs for many tasks of one template (after RANSAC): per task
    its verified matches, role group after role group (``group_starts``: ``groups_per_task``
    groups per task, flat), those of a group with more inliers than ``minimal`` checked; sorted
    by distance (stable); its seen start pairs (``start_t``/``start_k`` (T, r, d),
    ``start_seen`` (T, r)) first; pairs within ``tol`` of an earlier kept one dropped
    (``distinct_mask``'s rule). ``match_t`` index ``t_points``, ``match_k`` task ``t``'s rows
    ``k_starts[t]:k_starts[t+1]`` of ``k_points``/``k_index``.

    Returns the pairs of all tasks, flat (template points, task points, roles, template index,
    task index, checked) with ``offsets`` (T + 1), and per task the RANSAC rejections, the
    duplicates dropped and the number of candidates."""
    tasks = k_starts.shape[0] - 1
    dim = t_points.shape[1]
    slots = start_t.shape[1]
    size = match_t.shape[0] + tasks * slots
    out_t = np.empty((size, dim))
    out_k = np.empty((size, dim))
    out_roles = np.empty(size, np.uint8)
    out_ti = np.empty(size, np.int64)
    out_ki = np.empty(size, np.int64)
    out_checked = np.zeros(size, np.bool_)
    offsets = np.zeros(tasks + 1, np.int64)
    ransac = np.zeros(tasks, np.int64)
    duplicates = np.zeros(tasks, np.int64)
    candidates = np.zeros(tasks, np.int64)
    cand_t = np.empty((size, dim))
    cand_k = np.empty((size, dim))
    order = np.empty(size, np.int64)
    kept_rows = np.empty(size, np.int64)
    pick_t = np.empty(size, np.int64)
    pick_k = np.empty(size, np.int64)
    pick_d = np.empty(size)
    pick_c = np.empty(size, np.bool_)
    total = 0
    for t in range(tasks):
        base = k_starts[t]
        picked = 0
        for g in range(t * groups_per_task, (t + 1) * groups_per_task):
            lo, hi = group_starts[g], group_starts[g + 1]
            candidates[t] += hi - lo
            kept = 0
            for m in range(lo, hi):
                if inlier[m]:
                    kept += 1
            ransac[t] += (hi - lo) - kept
            for m in range(lo, hi):
                if inlier[m]:
                    pick_t[picked] = match_t[m]
                    pick_k[picked] = match_k[m]
                    pick_d[picked] = match_d[m]
                    pick_c[picked] = kept > minimal
                    picked += 1
        for a in range(picked):  # stable insertion sort by distance
            b = a
            while b > 0 and pick_d[order[b - 1]] > pick_d[a]:
                order[b] = order[b - 1]
                b -= 1
            order[b] = a
        count = 0
        starts = 0
        for s in range(slots):
            if start_seen[t, s]:
                for c in range(dim):
                    cand_t[count, c] = start_t[t, s, c]
                    cand_k[count, c] = start_k[t, s, c]
                count += 1
                starts += 1
        for a in range(picked):
            row = order[a]
            for c in range(dim):
                cand_t[count, c] = t_points[pick_t[row], c]
                cand_k[count, c] = k_points[base + pick_k[row], c]
            count += 1
        keep = distinct_mask(cand_t[:count], cand_k[:count], tol)
        kept_count = 0
        for row in range(count):
            if keep[row]:
                kept_rows[kept_count] = row
                kept_count += 1
        for m in range(kept_count):
            row = kept_rows[m]
            for c in range(dim):
                out_t[total, c] = cand_t[row, c]
                out_k[total, c] = cand_k[row, c]
            if row < starts:
                out_roles[total] = 1  # Role.START
                out_ti[total] = -1
                out_ki[total] = -1
                out_checked[total] = False
            else:
                pick = order[row - starts]
                out_roles[total] = t_roles[pick_t[pick]]
                out_ti[total] = t_index[pick_t[pick]]
                out_ki[total] = k_index[base + pick_k[pick]]
                out_checked[total] = pick_c[pick]
            total += 1
        matched_kept = 0
        for m in range(kept_count):
            if kept_rows[m] >= starts:
                matched_kept += 1
        duplicates[t] = picked - matched_kept
        offsets[t + 1] = total
    return (
        out_t[:total], out_k[:total], out_roles[:total], out_ti[:total], out_ki[:total],
        out_checked[:total], offsets, ransac, duplicates, candidates,
    )  # fmt: skip


def _warm_up() -> None:
    """Compile (or load from numba's cache) the kernels on three pairs."""
    points = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    distinct_mask(points, points, 1.0)
    layout_rows(np.array([-1, 0, 1], np.int64), np.array([3, 1, 1], np.uint8), points, 4)
    two = np.array([0, 3], np.int64)
    rows, cols, dist, *_ = row_matches(np.array([[1.0, 2.0, 3.0]]), two, 0.8, True)
    one = np.ones(len(rows), np.bool_)
    row_pairs(points, np.zeros(3, np.uint8), np.arange(3), points, np.arange(3),
              np.array([0, 3], np.int64), rows, cols, dist, one,
              np.array([0, len(rows)], np.int64), 1, 2,
              points[None, :1], points[None, :1], np.ones((1, 1), np.bool_), 1.0)  # fmt: skip


on_warm_up(_warm_up)
