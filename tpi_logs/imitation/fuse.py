"""Template fusion: warp several templates to the task, average them on one time base, then plan.

This is the paper's "weighted approach towards template selection" (VII): each template is warped
to the task by its own control points, the warped paths are brought to a common number of steps
(their weighted-mean length, cubic spline over normalised time), averaged with normalised weights,
and the average is planned as a template already in task space (identity control points), so the
cloud, the minimum-energy route and the plan adjustment still meet the task's waypoints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from tpi_logs.errors import TpiError
from tpi_logs.imitation.correspond import distinct_pairs
from tpi_logs.imitation.warp import fit_warp
from tpi_logs.resample import resample

if TYPE_CHECKING:
    from tpi_logs.imitation.adjust import Waypoint
    from tpi_logs.imitation.plan import Plan


def normalised_weights(weights: Sequence[float] | np.ndarray | None, count: int) -> np.ndarray:
    """``weights`` scaled to sum 1 (equal when None); they must be finite, >= 0, not all 0."""
    if count == 0:
        raise TpiError("fusion needs at least one template")
    w = np.ones(count) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if len(w) != count:
        raise TpiError(f"fusion: {len(w)} weights given for {count} templates")
    if not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise TpiError(f"fusion: weights must be finite, >= 0 and not all 0, got {w.tolist()}")
    return w / w.sum()


def fuse_paths(paths: Sequence[np.ndarray], weights: Sequence[float] | None = None) -> np.ndarray:
    """Weighted mean of ``paths`` (each (p_i, ...)) on the weighted-mean number of steps."""
    w = normalised_weights(weights, len(paths))
    steps = max(2, round(float(np.dot(w, [len(p) for p in paths]))))
    return np.einsum("k,k...->...", w, np.stack([resample(p, steps) for p in paths]))


def warped_path(
    template_path: np.ndarray,
    template_points: np.ndarray,
    task_points: np.ndarray,
    lam: float = 0.0,
) -> tuple[np.ndarray, tuple[str, ...]]:
    """The template path mapped into the task by the thin-plate spline of its control points."""
    warp = fit_warp(template_points, task_points, lam=lam)
    return warp.apply(template_path), warp.warnings


def task_anchors(task_points: Sequence[np.ndarray], tol: float) -> np.ndarray:
    """All templates' task control points, first template's first (its start), without twins.

    These are held fixed when the fused path is planned (the identity warp of the fused path).
    """
    points = np.concatenate([np.asarray(p, dtype=np.float64) for p in task_points])
    return points[distinct_pairs(points, points, tol)]


def imitate_fused(
    templates: Sequence[tuple[np.ndarray, ...]],
    task_points: np.ndarray | None = None,
    *,
    waypoints: Sequence[Waypoint] | None = None,
    weights: Sequence[float] | None = None,
    **imitate_options: object,
) -> Plan:
    """One plan from several templates: ``(template_path, template_points)`` pairs sharing the
    ``task_points``, or ``(template_path, template_points, task_points)`` triples of their own.

    Each path is warped to the task by its own thin-plate spline, the warped paths are fused
    (``fuse_paths``) and the fusion is planned by the core's ``imitate`` as a template already in
    task space: identity control points at every task control point, so the cloud, the route and
    the plan adjustment run on the fused path and ``waypoints`` are met as in a single plan. The
    weights and the per-template warp warnings are recorded in the plan's ``warnings``.
    """
    # the core planner lands beside this module; imported here so the fusion helpers stand alone
    from tpi_logs.imitation.plan import imitate

    items = [_unpack(t, task_points, n) for n, t in enumerate(templates)]
    w = normalised_weights(weights, len(items))
    lam = float(imitate_options.get("lam", 0.0))  # type: ignore[arg-type]
    warped, notes = [], []
    for n, (path, source, target) in enumerate(items):
        mapped, warnings = warped_path(path, source, target, lam)
        warped.append(mapped)
        notes.extend(f"template {n}: {note}" for note in warnings)
    fused = fuse_paths(warped, w)
    anchors = task_anchors([target for _, _, target in items], tol=1e-9 * _extent(fused))
    plan = imitate(fused, anchors, anchors, waypoints=waypoints, **imitate_options)
    summary = f"fused {len(items)} templates, weights " + " ".join(f"{x:.3f}" for x in w)
    return replace(plan, warnings=(summary, *notes, *plan.warnings))


def _unpack(item: tuple[np.ndarray, ...], task_points: np.ndarray | None, n: int):
    """(path, template points, task points) of one template entry, checked for shape."""
    if len(item) == 3:
        path, source, target = item
    elif len(item) == 2 and task_points is not None:
        path, source = item
        target = task_points
    else:
        raise TpiError(
            f"fusion: template {n} must be (path, template_points) with task_points given, "
            "or (path, template_points, task_points)"
        )
    source, target = np.asarray(source, dtype=np.float64), np.asarray(target, dtype=np.float64)
    if source.shape != target.shape:
        raise TpiError(
            f"fusion: template {n} has {source.shape} template and {target.shape} task points"
        )
    return np.asarray(path, dtype=np.float64), source, target


def _extent(path: np.ndarray) -> float:
    """Size of a path's bounding box, at least 1 (a tolerance scale)."""
    flat = path.reshape(len(path), -1)
    return max(1.0, float(np.ptp(flat, axis=0).max()))
