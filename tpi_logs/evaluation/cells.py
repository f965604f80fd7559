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

from tpi_logs.choices import BASES, METRIC_SPACES, METRICS, Basis, Method
from tpi_logs.evaluation.cases import TaskCase
from tpi_logs.imitation.plan import Plan
from tpi_logs.metrics import human_at, keyed_metrics, metric_key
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


def _finite(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _finite(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


Measured = tuple[Cell, dict[str, np.ndarray], TaskCase]
"""A cell, its planned hand paths (per camera px, ``3d`` mm) and its task."""


def measure(items: Sequence[Measured]) -> None:
    """Fill the metrics of many cells: APD, MSD, R² against the human path, over time and arc
    length, all pairs of one space in one batched resampling (``metrics.keyed_metrics``).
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
        resampled = {b: _humans_at([(len(p), t) for _, p, t in group], space, b) for b in BASES}
        values = keyed_metrics(space, plans, humans, resampled=resampled)
        for n, (cell, _, _) in enumerate(group):
            for key, column in values.items():
                cell[key] = _finite(column[n])


def _humans_at(plans: list[tuple[int, TaskCase]], space: str, basis: Basis) -> list[np.ndarray]:
    """The human path of each (plan length, task) resampled as the metrics compare it
    (``metrics.human_at``), kept in the task for the next plan of that length (later rows)."""
    keys = [(id(t), (space, basis, max(n, len(t.human[space])))) for n, t in plans]  # type: ignore[index]
    found: dict[tuple[int, tuple[str, str, int]], np.ndarray | None] = {}
    todo: dict[tuple[int, tuple[str, str, int]], tuple[int, TaskCase]] = {}
    for (n, task), key in zip(plans, keys, strict=True):
        if key not in found:
            found[key] = task.resampled.get(key[1])
            if found[key] is None:
                todo[key] = (n, task)
    humans = [t.human[space] for _, t in todo.values()]  # type: ignore[index]
    made = human_at(humans, [n for n, _ in todo.values()], basis=basis)
    for (key, (_, task)), human in zip(todo.items(), made, strict=True):
        found[key] = human
        task.keep_resampled(key[1], human)
    return [found[key] for key in keys]  # type: ignore[misc]


def failed(cell: dict[str, Any], problem: str) -> dict[str, Any]:
    cell.update(status=FAILED, problem=problem)
    return cell


def record_adjustment(cell: dict[str, Any], task: TaskCase, made: dict[str, Plan]) -> None:
    """The plan adjustment of a cell's camera plans: most re-warps, and whether every camera met
    the waypoints (only for tasks that have waypoints)."""
    cell["ipa_iterations"] = max(p.ipa_iterations for p in made.values())
    if len(task.scene.waypoints.get("left", ())):
        cell["waypoint_hit"] = all(bool(p.waypoints_met.all()) for p in made.values())
