"""``correspond`` of one template scene against many task scenes in one camera, in few calls.

A study scores every template against every task: ~10⁴ correspondences of a few dozen features
each, where the per-pair Python and numpy calls cost several times OpenCV's RANSAC. For one
template (a row) ``correspond_row`` computes each role's descriptor distances against all the
row's tasks at once, matches them in one compiled call (``correspond_kernels.row_matches``),
runs RANSAC per pair and role as ``correspond`` does (``verify_matches``), and assembles every
pair's control points in one more call (``row_pairs``): the same pairs, bit for bit. Pairs whose
verified matches are too few go through the relaxed tier the same way, then ``correspond``'s
layout rule (``correspond._ladder``'s order).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tpi_logs import compiled
from tpi_logs.errors import NoTemplateError, TpiError
from tpi_logs.imitation.correspond import (
    REJECTION_REASONS,
    RELAXED_RATIO,
    STEERING_ROLES,
    Correspondence,
    Matchable,
    Model,
    _Group,
    _relaxed_or_layout,
    _too_few,
    correspond,
    minimal_sample,
    verify_matches,
)
from tpi_logs.imitation.correspond_kernels import row_matches, row_pairs
from tpi_logs.template import CAMERAS, MARKERS, Scene, hand_index

MODELS = ("similarity", "affine")
"""The 2-D models of ``verify_matches``."""
Outcome = Correspondence | TpiError
"""A pair's correspondence, or the error ``correspond`` raised for it."""


def correspond_row(
    template: Scene,
    tasks: Sequence[Scene],
    camera: str,
    t_side: Matchable,
    k_sides: Sequence[Matchable],
    *,
    ratio: float = 0.8,
    mutual: bool = True,
    ransac_threshold: float = 4.0,
    model: Model = "similarity",
    anchors: Sequence[str] = ("shoulder",),
    min_separation: float = 1.0,
    min_pairs: int = 3,
    fallback: bool = True,
    markers: Sequence[str] = MARKERS,
) -> list[Outcome]:
    """``correspond(template, task, camera, sides=(t_side, k_side), ...)`` for every task, or
    the ``TpiError`` it raises, in task order; compiled once the kernels are ready, the loop of
    ``correspond`` until then (and for what the row path does not take: another number of start
    markers than ``markers``, an anchor not among them, arguments ``correspond`` refuses)."""
    options = {
        "ratio": ratio, "mutual": mutual, "ransac_threshold": ransac_threshold, "model": model,
        "anchors": anchors, "min_separation": min_separation, "min_pairs": min_pairs,
        "fallback": fallback, "markers": markers,
    }  # fmt: skip

    def one(n: int) -> Outcome:
        try:
            return correspond(template, tasks[n], camera, sides=(t_side, k_sides[n]), **options)
        except TpiError as exc:
            return exc

    starts = _starts(template, tasks, camera, anchors, markers) if compiled.ready() else None
    if starts is None or camera not in CAMERAS or t_side.camera != camera or model not in MODELS:
        return [one(n) for n in range(len(tasks))]
    start_t, start_k, seen, hand_known = starts
    found: list[Outcome | None] = [None] * len(tasks)
    rows = []
    for n, k_side in enumerate(k_sides):
        if k_side.camera != camera:
            found[n] = one(n)  # correspond's refusal
        elif not hand_known[n]:
            found[n] = NoTemplateError(
                f"{camera}: the start hand position is not known in both scenes"
            )
        else:
            rows.append(n)
    def tier(members: list[int], tier_ratio: float, tier_mutual: bool) -> list | None:
        if not members:
            return []
        sides = [k_sides[n] for n in members]
        return _assemble_row(t_side, sides, tier_ratio, tier_mutual, model, ransac_threshold,
                             start_t[members], start_k[members], seen[members], min_separation,
                             background=members is rows)  # fmt: skip

    made = tier(rows, ratio, mutual)
    if made is None:  # a distance that is not finite: correspond's own rule for it
        return [one(n) for n in range(len(tasks))]
    weak, strict = [], {}
    for n, corr in zip(rows, made, strict=True):
        if corr.k >= min_pairs:
            found[n] = corr
            continue
        problem = _too_few(camera, corr, min_pairs, corr.rejected)
        if not fallback:
            found[n] = NoTemplateError(problem)
            continue
        weak.append(n)
        strict[n] = (corr, problem)
    relaxed = tier(weak, max(ratio, RELAXED_RATIO), True)  # _ladder's next tiers
    if relaxed is None:
        return [one(n) for n in range(len(tasks))]
    for n, corr in zip(weak, relaxed, strict=True):
        first, problem = strict[n]
        found[n] = _relaxed_or_layout(camera, t_side, k_sides[n], first, corr, problem,
                                      model=model, min_pairs=min_pairs,
                                      min_separation=min_separation)  # fmt: skip
    return found  # type: ignore[return-value]


def _starts(
    template: Scene,
    tasks: Sequence[Scene],
    camera: str,
    anchors: Sequence[str],
    markers: Sequence[str],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """``correspond.start_pairs`` of every task, stacked (T, r, d) with the rows seen in both
    (T, r) and whether the hand is (T,); None when a scene lacks the camera or its start rows
    are not one per marker (``correspond`` itself then says why or takes its other rule)."""
    markers = tuple(markers)
    if any(name not in markers for name in anchors):
        return None
    scenes = [template, *tasks]
    if any(camera not in s.features or camera not in s.start for s in scenes):
        return None
    rows = [hand_index(markers)]
    rows += [markers.index(a) for a in anchors if markers.index(a) not in rows]
    t_start = np.asarray(template.start[camera], dtype=np.float64)
    k_all = [np.asarray(s.start[camera], dtype=np.float64) for s in tasks]
    if len(t_start) != len(markers) or any(k.shape != t_start.shape for k in k_all):
        return None
    a = t_start[rows]
    b = np.stack([k[rows] for k in k_all]) if k_all else np.zeros((0, *a.shape))
    a = np.broadcast_to(a, b.shape)
    seen = np.isfinite(a).all(2) & np.isfinite(b).all(2)
    hand = np.isfinite(a[:, 0]).all(1) & np.isfinite(b[:, 0]).all(1)
    return np.ascontiguousarray(a), np.ascontiguousarray(b), seen, hand


def _distances(a: _Group, groups: Sequence[_Group]) -> np.ndarray:
    """(n, Σm) descriptor distances of group ``a`` against ``groups`` side by side, the bits of
    ``correspond._nearest``: its product per pair (the same BLAS call), the rest elementwise."""
    products = np.concatenate([a.twice @ b.descriptors.T for b in groups], axis=1)
    squared = np.concatenate([b.squared for b in groups])
    return np.sqrt(np.maximum(a.squared[:, None] + squared[None, :] - products, 0.0))


def _assemble_row(
    t_side: Matchable,
    k_sides: Sequence[Matchable],
    ratio: float,
    mutual: bool,
    model: Model,
    threshold: float,
    start_t: np.ndarray,
    start_k: np.ndarray,
    seen: np.ndarray,
    min_separation: float,
    *,
    background: bool = True,
) -> list[Correspondence] | None:
    """``correspond._assemble``'s strict tier for each of ``k_sides`` (see the module); None
    when a descriptor distance is not finite. ``background``: count the template's background
    features among the rejected (the strict tier does, the relaxed one does not)."""
    tasks = len(k_sides)
    roles = STEERING_ROLES
    minimal = minimal_sample(model, t_side.points.shape[1])
    ratio_rejected = np.zeros(tasks, np.int64)
    mutual_rejected = np.zeros(tasks, np.int64)
    # per (task, role): the template rows, task rows and distances of its ratio/mutual matches
    found: list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = [[] for _ in range(tasks)]
    empty_i, empty_d = np.zeros(0, np.int64), np.zeros(0)
    for role in roles:
        a = t_side.groups[role]
        with_role = [n for n, k in enumerate(k_sides) if len(k.groups[role].rows)]
        if not len(a.rows) or not with_role:
            for n in range(tasks):
                ratio_rejected[n] += len(a.rows)
                found[n].append((empty_i, empty_i, empty_d))
            continue
        groups = [k_sides[n].groups[role] for n in with_role]
        columns = np.cumsum([0, *(len(b.rows) for b in groups)]).astype(np.int64)
        distances = _distances(a, groups)
        if not np.isfinite(distances).all():
            return None
        rows, cols, dist, counts, ratio_no, mutual_no = row_matches(
            distances, columns, float(ratio), bool(mutual)
        )
        ends = np.cumsum(counts)
        at = dict(zip(with_role, range(len(with_role)), strict=True))
        for n in range(tasks):
            if n not in at:
                ratio_rejected[n] += len(a.rows)
                found[n].append((empty_i, empty_i, empty_d))
                continue
            m = at[n]
            lo, hi = (ends[m - 1] if m else 0), ends[m]
            ratio_rejected[n] += ratio_no[m]
            mutual_rejected[n] += mutual_no[m]
            found[n].append((a.rows[rows[lo:hi]], groups[m].rows[cols[lo:hi]], dist[lo:hi]))
    inliers = []
    for n, k_side in enumerate(k_sides):
        for i, j, _ in found[n]:
            inliers.append(
                verify_matches(t_side.points[i], k_side.points[j], model=model, threshold=threshold)
            )
    flat = [part for per_task in found for part in per_task]
    match_t = np.concatenate([i for i, _, _ in flat]).astype(np.int64)
    match_k = np.concatenate([j for _, j, _ in flat]).astype(np.int64)
    match_d = np.concatenate([d for _, _, d in flat]).astype(np.float64)
    group_starts = np.cumsum([0, *(len(i) for i, _, _ in flat)]).astype(np.int64)
    inlier = np.concatenate(inliers).astype(np.bool_) if inliers else np.zeros(0, np.bool_)
    k_starts = np.cumsum([0, *(len(k.points) for k in k_sides)]).astype(np.int64)
    k_points = np.ascontiguousarray(np.concatenate([k.points for k in k_sides]), np.float64)
    k_index = np.concatenate([k.index for k in k_sides]).astype(np.int64)
    t_points = np.ascontiguousarray(t_side.points, np.float64)
    (out_t, out_k, out_roles, out_ti, out_ki, out_checked, offsets, ransac, duplicates,
     candidates) = row_pairs(
        t_points, np.ascontiguousarray(t_side.roles, np.uint8), t_side.index.astype(np.int64),
        k_points, k_index, k_starts, match_t, match_k, match_d, inlier, group_starts,
        len(roles), minimal, start_t, start_k, seen, float(min_separation),
    )  # fmt: skip
    skipped = len(t_side.features) - len(t_side.index) if background else 0
    made = []
    for n in range(tasks):
        lo, hi = offsets[n], offsets[n + 1]
        rejected = dict.fromkeys(REJECTION_REASONS, 0)
        rejected.update(
            background=skipped, ratio=int(ratio_rejected[n]), mutual=int(mutual_rejected[n]),
            ransac=int(ransac[n]), duplicate=int(duplicates[n]),
        )  # fmt: skip
        made.append(
            Correspondence(
                camera=t_side.camera,
                template_points=out_t[lo:hi],
                task_points=out_k[lo:hi],
                roles=out_roles[lo:hi],
                template_index=out_ti[lo:hi],
                task_index=out_ki[lo:hi],
                checked=out_checked[lo:hi],
                candidates=int(candidates[n]),
                rejected=rejected,
            )
        )
    return made
