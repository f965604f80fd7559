"""The study's work: the cells of template rows and of fused plans, in chunks for workers.

``template_row`` plans one template into every task (all of the row's warps and routes in one
``imitate_batch`` per camera) and adds the DMP baseline's cells; ``fused_cell`` plans one task from
its K best templates. ``run_rows`` and ``run_fused`` do one chunk of either and are what the
runner sends to its workers; their ``tasks`` argument may be a ``runner.Shared`` handle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tpi_logs.errors import TpiError
from tpi_logs.evaluation.baseline import baseline_row, dmp_available
from tpi_logs.evaluation.cases import StudyOptions, TaskCase
from tpi_logs.evaluation.cells import Cell, failed, measure, new_cell, record_adjustment
from tpi_logs.evaluation.geometry import with_3d
from tpi_logs.evaluation.report import CellText
from tpi_logs.evaluation.runner import shared_value
from tpi_logs.imitation.correspond import weakest
from tpi_logs.imitation.fuse import STEREO_FUSION, imitate_fused
from tpi_logs.imitation.plan import imitate_batch
from tpi_logs.imitation.select import TemplateScore, fusion_weights, scene_sides, score_pairs
from tpi_logs.planning.task import camera_mismatch, obstacles_in, waypoints_in
from tpi_logs.template import CAMERAS, Scene, Template, hand_index


@dataclass
class Chunk:
    """What one worker returns: cell rows and, optionally, the left-camera plans (float32)."""

    index: int
    cells: list[Cell]
    plans: list[tuple[int, int, np.ndarray]] = field(default_factory=list)  # (in, out, (p, 2))
    text: CellText | None = None  # the cells formatted for the matrix files, when asked for


def _scores(
    template: Template, tasks: Sequence[TaskCase], own: TaskCase | None = None
) -> list[TemplateScore]:
    """The selection score of the template for each task, its correspondences per camera: the
    template's features prepared once, each task's once per process (``TaskCase.sides``);
    ``own`` is the task whose scene is the template's (its sides serve for both)."""
    t_sides = own.sides() if own is not None else scene_sides(template.scene)
    scores = score_pairs(
        [(template, task.scene) for task in tasks], sides=[(t_sides, t.sides()) for t in tasks]
    )
    mismatch: dict[tuple, str] = {}  # camera_mismatch depends only on the task's cameras
    for score, task in zip(scores, tasks, strict=True):
        if score.usable:
            key = task.cameras_key()
            if key not in mismatch:
                mismatch[key] = camera_mismatch(template.scene.calibration, task.scene.calibration)
            score.problem = mismatch[key]
    return scores


def _own_task(template: Template, tasks: Sequence[TaskCase]) -> TaskCase | None:
    """The task whose scene is ``template``'s own demonstration's (the default tasks)."""
    return next((t for t in tasks if t.own == template.id), None)


def _start(scene: Scene, camera: str, hand: int) -> np.ndarray | None:
    point = np.asarray(scene.start[camera], float)[hand]
    return point if np.isfinite(point).all() else None


def _inputs(task: TaskCase, camera: str, hand: int) -> tuple[list | None, list | None, Any]:
    """A task's waypoints and obstacles in ``camera`` (None for none: ``imitate_batch`` then
    skips checking them) and its start hand, made once per task and process."""
    key = (camera, hand)
    made = task.memo.get(key)
    if made is None:
        made = task.memo[key] = (
            waypoints_in(task.scene, camera) or None,
            obstacles_in(task.scene, camera) or None,
            _start(task.scene, camera, hand),
        )
    return made


def template_row(
    template: Template, tasks: Sequence[TaskCase], options: StudyOptions
) -> tuple[list[Cell], list[tuple[int, int, np.ndarray]]]:
    """Cells of one template against every task: its single-template plans and the baseline."""
    hand = hand_index(template.marker_names)
    scores = _scores(template, tasks, _own_task(template, tasks))
    usable = [j for j, s in enumerate(scores) if s.usable]
    cells = []
    for task, score in zip(tasks, scores, strict=True):
        cell = new_cell(template, task, "tpi")
        cell["score"] = score.score if score.usable else None
        if score.usable:
            cell.update(evidence=score.evidence, confidence=score.confidence)
        cells.append(cell if score.usable else failed(cell, score.problem))
    plans: dict[str, list] = {}
    for camera in CAMERAS:
        corr = [scores[j].cameras[camera].correspondence for j in usable]
        plans[camera] = (
            imitate_batch(
                [template.paths[camera][:, hand]] * len(usable),
                [c.template_points for c in corr],
                [c.task_points for c in corr],
                waypoints=[_inputs(tasks[j], camera, hand)[0] for j in usable],
                obstacles=[_inputs(tasks[j], camera, hand)[1] for j in usable],
                starts=[_inputs(tasks[j], camera, hand)[2] for j in usable],
                **options.planner(),
            )
            if usable
            else []
        )
    kept, planned = [], []
    for n, j in enumerate(usable):
        task, cell = tasks[j], cells[j]
        made = {c: plans[c][n] for c in CAMERAS}
        record_adjustment(cell, task, made)
        planned.append(({c: made[c].path for c in CAMERAS}, task.scene))
        if options.plan_paths:
            kept.append((template.labels.experiment, task.labels.experiment, made["left"].path))
    planned_3d = with_3d(planned, options.grid)
    measured = [(cells[j], paths, tasks[j]) for j, paths in zip(usable, planned_3d, strict=True)]
    if options.baseline and dmp_available():
        baseline, more = baseline_row(template, tasks, scores, usable)
        cells += baseline
        measured += more
    measure(measured)
    return cells, kept


def fused_cell(
    task: TaskCase,
    templates: Sequence[Template],
    options: StudyOptions,
    own: dict[str, TaskCase] | None = None,
) -> Cell:
    """The fused plan of ``task`` from ``templates`` (the K best), weighted by their scores.
    ``own`` maps a template id to the task of its own scene, when there is one."""
    own = own or {}
    best = templates[0]
    cell = new_cell(best, task, "fused")
    cell["template"] = "+".join(t.id for t in templates)
    scores = [_scores(t, [task], own.get(t.id))[0] for t in templates]
    if not all(s.usable for s in scores):
        return failed(cell, next(s.problem for s in scores if not s.usable))
    weights = fusion_weights(scores)
    cell["score"] = float(np.mean(weights))
    cell.update(
        evidence=weakest(s.evidence for s in scores),
        confidence=min(s.confidence for s in scores),
    )
    made = {}
    try:
        for camera in CAMERAS:
            items = [
                (
                    t.paths[camera][:, hand_index(t.marker_names)],
                    s.cameras[camera].correspondence.template_points,
                    s.cameras[camera].correspondence.task_points,
                )
                for t, s in zip(templates, scores, strict=True)
            ]
            made[camera] = imitate_fused(
                items,
                waypoints=waypoints_in(task.scene, camera),
                obstacles=obstacles_in(task.scene, camera),
                weights=weights,
                start=_start(task.scene, camera, hand_index(best.marker_names)),
                **STEREO_FUSION,
                **options.planner(),
            )
    except TpiError as exc:
        return failed(cell, f"fusion: {exc}")
    steps = min(len(p.path) for p in made.values())
    record_adjustment(cell, task, made)
    steps_made = {c: p.path[:steps] for c, p in made.items()}
    paths = with_3d([(steps_made, task.scene)], options.grid)[0]
    measure([(cell, paths, task)])
    return cell


def run_rows(
    index: int, templates: list[Template], tasks: Any, options: StudyOptions, text: bool = False
) -> Chunk:
    """One chunk of template rows against every task (``text``: its cells formatted too)."""
    tasks = shared_value(tasks)
    chunk = Chunk(index, [])
    for template in templates:
        cells, kept = template_row(template, tasks, options)
        chunk.cells += cells
        chunk.plans += [(a, b, p.astype(np.float32)) for a, b, p in kept]
    if text:
        chunk.text = CellText.of(chunk.cells)
    return chunk


def run_fused(
    index: int,
    jobs: list[tuple[int, list[Template]]],
    tasks: Any,
    options: StudyOptions,
    text: bool = False,
) -> Chunk:
    """One chunk of fused plans: (task index, its K templates) per job."""
    tasks = shared_value(tasks)
    own = {t.own: t for t in tasks if t.own}
    chunk = Chunk(index, [fused_cell(tasks[j], ts, options, own) for j, ts in jobs])
    if text:
        chunk.text = CellText.of(chunk.cells)
    return chunk
