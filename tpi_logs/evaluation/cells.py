"""One cell of the study: a (template, task, method) row, its fields and its metrics.

A cell is a plain dict (one JSON line of ``cells.jsonl``): the fields ``CELL_KEYS`` (made by
``new_cell``) and one metric per ``metric_key(metric, basis, space)``. ``measure`` fills the
metrics of many cells against their tasks' human paths.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from tpi_logs import compiled
from tpi_logs.choices import BASES, METRIC_SPACES, METRICS, Method, MetricSpace
from tpi_logs.errors import InvalidArgumentError
from tpi_logs.evaluation.cases import TaskCase
from tpi_logs.evaluation.kernels import pair_metrics, pair_metrics_given, resample_each
from tpi_logs.imitation.result import Plan
from tpi_logs.metrics import keyed_metrics, metric_key, path_metrics_many
from tpi_logs.template import Template

Cell = dict[str, Any]
"""One row of ``cells.jsonl``: ``CELL_KEYS`` and the ``METRIC_KEYS`` that could be measured."""

CELL_KEYS: tuple[str, ...] = (
    "template",
    "template_experiment",
    "template_subject",
    "task",
    "task_experiment",
    "task_subject",
    "method",
    "status",
    "problem",
    "score",
    "evidence",
    "confidence",
    "waypoint_hit",
    "ipa_iterations",
)
OK, NO_HUMAN, FAILED = "ok", "no_human_path", "failed"


METRIC_KEYS: tuple[str, ...] = tuple(
    metric_key(m, b, s) for s in METRIC_SPACES for b in BASES for m in METRICS
)
COLUMNS: tuple[str, ...] = CELL_KEYS + METRIC_KEYS


def new_cell(template: Template, task: TaskCase, method: Method) -> Cell:
    """The cell of ``template`` planned into ``task`` by ``method``, not yet measured."""
    cell: Cell = dict.fromkeys(CELL_KEYS)
    cell.update(
        template=template.id,
        template_experiment=template.labels.experiment,
        template_subject=template.labels.subject,
        task=task.name,
        task_experiment=task.labels.experiment,
        task_subject=task.labels.subject,
        method=method,
        status=OK,
        problem="",
    )
    return cell


Measured = tuple[Cell, dict[str, np.ndarray], TaskCase]
"""A cell, its planned hand paths (per camera px, ``3d`` mm) and its task."""


def measure(items: Sequence[Measured]) -> None:
    """Fill the metrics of many cells: APD, MSD, R² against the human path, over time and arc
    length, all pairs of one space in one compiled call per basis (``study_metrics``).
    A space whose plan is not finite stays empty; a task without a human path has no metrics."""
    pairs: dict[str, list[tuple[dict[str, Any], np.ndarray, TaskCase]]] = {}
    for cell, paths, task in items:
        if task.human is None:
            cell["status"] = NO_HUMAN
            continue
        for space, planned in paths.items():
            if np.isfinite(planned).all():
                pairs.setdefault(space, []).append((cell, planned, task))
    for space, group in pairs.items():
        plans = [p for _, p, _ in group]
        humans = [t.human[space] for _, _, t in group]  # type: ignore[index]
        values = study_metrics(space, plans, humans, memos=[t.memo for _, _, t in group])
        columns = {key: column.tolist() for key, column in values.items()}
        for n, (cell, _, _) in enumerate(group):
            for key, column in columns.items():
                value = column[n]
                cell[key] = value if math.isfinite(value) else None


def study_metrics(
    space: MetricSpace,
    plans: Sequence[np.ndarray],
    humans: Sequence[np.ndarray],
    *,
    memos: Sequence[dict[Any, Any]] | None = None,
) -> dict[str, np.ndarray]:
    """``metrics.keyed_metrics`` of many (plan, human) pairs of (p, d) paths, the same bits:
    ``kernels.pair_metrics`` per basis once the kernels are compiled (``keyed_metrics`` until
    then, and for paths that are not finite), the pairs whose spline is one of scipy's special
    cases by ``metrics.path_metrics_many``.

    ``memos`` (one per pair, e.g. its task's ``TaskCase.memo``): each human path is resampled
    once per point count and basis (``kernels.resample_each``) and kept there for the next
    pairs of that human (``kernels.pair_metrics_given``) — the same points, so the same bits."""
    a = [np.asarray(p, dtype=float) for p in plans]
    b = [np.asarray(h, dtype=float) for h in humans]
    if len(a) != len(b):
        raise InvalidArgumentError(f"{len(a)} plans but {len(b)} human paths")
    for p, h in zip(a, b, strict=True):
        if p.ndim != 2 or p.shape[1:] != h.shape[1:] or len(p) < 2 or len(h) < 2:
            raise InvalidArgumentError(f"paths {p.shape} and {h.shape} are not comparable")
    out: dict[str, np.ndarray] = {}
    if not a:
        return {metric_key(m, basis, space): np.zeros(0) for basis in BASES for m in METRICS}
    flat = [np.ascontiguousarray(np.concatenate(paths)) for paths in (a, b)]
    if not (compiled.ready() and np.isfinite(flat[0]).all() and np.isfinite(flat[1]).all()):
        return keyed_metrics(space, a, b)  # not finite: its values, or its refusal
    at = [np.cumsum([0, *map(len, paths)]).astype(np.int64) for paths in (a, b)]
    for basis in BASES:
        if memos is None:
            values, done = pair_metrics(flat[0], at[0], flat[1], at[1], basis == "arc")
        else:
            values, done = _given_humans(space, basis == "arc", flat[0], at[0], b, memos)
        rest = np.flatnonzero(~done)
        if len(rest):
            made = path_metrics_many([a[i] for i in rest], [b[i] for i in rest], basis=basis)
            values[:, rest] = made.apd, made.msd, made.r2
        for row, metric in enumerate(METRICS):
            out[metric_key(metric, basis, space)] = values[row]
    return out


def _given_humans(
    space: str,
    arc: bool,
    plans: np.ndarray,
    plan_at: np.ndarray,
    humans: list[np.ndarray],
    memos: Sequence[dict[Any, Any]],
) -> tuple[np.ndarray, np.ndarray]:
    """``pair_metrics`` of the pairs with each human resampled from (or into) its memo."""
    lengths = np.diff(plan_at)
    keys = [
        ("resampled human", space, arc, max(int(p), len(h)))
        for p, h in zip(lengths, humans, strict=True)
    ]
    missing: dict[tuple[int, int], int] = {}  # (memo, points) → a pair that needs it
    for n, (memo, key) in enumerate(zip(memos, keys, strict=True)):
        if key not in memo:
            missing.setdefault((id(memo), key[3]), n)
    if missing:
        todo = list(missing.values())
        paths = np.ascontiguousarray(np.concatenate([humans[n] for n in todo]))
        starts = np.cumsum([0, *(len(humans[n]) for n in todo)]).astype(np.int64)
        points = np.array([keys[n][3] for n in todo], np.int64)
        made, ok = resample_each(paths, starts, points, arc)
        ends = np.cumsum(points)
        for n, end, count, fine in zip(todo, ends, points, ok, strict=True):
            memos[n][keys[n]] = made[end - count : end] if fine else None  # None: scipy's case
    given = [memo[key] for memo, key in zip(memos, keys, strict=True)]
    special = np.array([h is None for h in given])
    dim = plans.shape[1]
    given = [
        np.zeros((key[3], dim)) if h is None else h for h, key in zip(given, keys, strict=True)
    ]
    human_at = np.cumsum([0, *(len(h) for h in given)]).astype(np.int64)
    values, done = pair_metrics_given(plans, plan_at, np.concatenate(given), human_at, arc)
    return values, done & ~special


def failed(cell: dict[str, Any], problem: str) -> dict[str, Any]:
    cell.update(status=FAILED, problem=problem)
    return cell


def record_adjustment(cell: dict[str, Any], task: TaskCase, made: dict[str, Plan]) -> None:
    """The plan adjustment of a cell's camera plans: most re-warps, and whether every camera met
    the waypoints (only for tasks that have waypoints)."""
    cell["ipa_iterations"] = max(p.ipa_iterations for p in made.values())
    if len(task.scene.waypoints.get("left", ())):
        cell["waypoint_hit"] = all(bool(p.waypoints_met.all()) for p in made.values())
