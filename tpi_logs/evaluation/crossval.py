"""The paper's N×N cross-validation (VI): every stored template planned into every task scene.

For template i and task j the hand path of i is imitated in each camera (correspondences from
``score_template``, warp and route of all of row i's tasks in one ``imitate_batch``), the two
image plans are triangulated, and each is compared with the human path recorded in scene j:
APD, MSD and R² resampled over time and over arc length. Rows are computed in chunks, in worker
processes or on a Dask cluster, and each chunk's cells are written to its own JSONL part file as
it arrives; the parts are joined in chunk order, so the result does not depend on the schedule
and no N×N plans are ever held. Optional extra rows per task: fused plans (``fuse`` best
templates other than the task's own demonstration) and a DMP baseline (``movement_primitives``).
"""

from __future__ import annotations

import heapq
import json
import math
import os
import shutil
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from tpi_logs.atomic import atomic_path
from tpi_logs.errors import TpiError
from tpi_logs.evaluation import metrics as path_metrics
from tpi_logs.evaluation.report import (
    BASES,
    FAILED,
    METRICS,
    NO_HUMAN,
    OK,
    REPORT_FILES,
    Summary,
    metric_key,
    read_cells,
)
from tpi_logs.imitation.fuse import imitate_fused
from tpi_logs.imitation.plan import Plan, imitate_batch
from tpi_logs.imitation.select import TemplateScore, score_template
from tpi_logs.planning.task import camera_mismatch, obstacles_in, waypoints_in
from tpi_logs.template import CAMERAS, Labels, Role, Scene, Template, hand_index
from tpi_logs.vision.stereo import project, triangulate, triangulate_path

MM = 1000.0
"""3-D paths are compared in millimetres."""


@dataclass
class TaskCase:
    """One task scene and the human hand path recorded in it (``None``: metrics are missing).

    ``human`` holds ``left``/``right`` (q, 2) px and ``3d`` (q, 3) mm; ``own`` is the id of the
    template that is this scene's demonstration (its self-mapping), "" for task logs.
    """

    name: str
    labels: Labels
    scene: Scene
    human: dict[str, np.ndarray] | None
    own: str = ""


@dataclass(frozen=True)
class StudyOptions:
    """What decides the study's plans (the planner's defaults are the paper's)."""

    radius: float = 2.0
    grid: float = 1.0
    lam: float = 0.0
    route: str = "dp"
    max_iterations: int = 10
    fuse: int = 0  # K > 1: also a fused plan of the K best other templates per task
    baseline: bool = True  # also the DMP baseline, when movement_primitives is installed
    plan_paths: bool = True  # keep the left-camera plans (for the Fig. 3 plot)

    def planner(self) -> dict[str, Any]:
        return {
            "lam": self.lam,
            "radius": self.radius,
            "grid": self.grid,
            "route": self.route,
            "max_iterations": self.max_iterations,
        }


@dataclass
class Chunk:
    """What one worker returns: cell rows and, optionally, the left-camera plans (float32)."""

    index: int
    cells: list[dict[str, Any]]
    plans: list[tuple[int, int, np.ndarray]] = field(default_factory=list)  # (in, out, (p, 2))


def human_of(template: Template) -> dict[str, np.ndarray]:
    """The hand path of a demonstration: per camera px and 3-D mm."""
    return _hand_paths(template.paths, template.path_3d, hand_index(template.marker_names))


def _hand_paths(
    paths: dict[str, np.ndarray], path_3d: np.ndarray, hand: int
) -> dict[str, np.ndarray]:
    """Marker ``hand`` of tracked paths (p, m, ·): per camera px and ``3d`` mm."""
    human = {c: np.asarray(paths[c][:, hand], float) for c in CAMERAS}
    human["3d"] = np.asarray(path_3d[:, hand], float) * MM
    return human


def cases_of_templates(templates: Sequence[Template]) -> list[TaskCase]:
    """The default tasks: the demonstrations' own scenes, their recorded paths the human paths."""
    return [TaskCase(t.id, t.labels, t.scene, human_of(t), own=t.id) for t in templates]


BY = {"time": "time", "arc": "arclength"}
"""Report basis → the resampling of ``metrics.path_metrics``."""


def _finite(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _base_cell(template: Template, task: TaskCase, method: str) -> dict[str, Any]:
    return {
        "template": template.id,
        "template_experiment": template.labels.experiment,
        "template_subject": template.labels.subject,
        "task": task.name,
        "task_experiment": task.labels.experiment,
        "task_subject": task.labels.subject,
        "method": method,
        "status": OK,
        "problem": "",
        "score": None,
        "waypoint_hit": None,
        "ipa_iterations": None,
    }


Measured = tuple[dict[str, Any], dict[str, np.ndarray], TaskCase]
"""A cell, its planned hand paths (per camera px, ``3d`` mm) and its task."""


def _measure(items: Sequence[Measured]) -> None:
    """Fill the metrics of many cells: APD, MSD, R² against the human path, over time and arc
    length, all pairs of one space in one batched resampling (``metrics.path_metrics_many``).
    A space whose plan is not finite stays empty; a task without a human path has no metrics."""
    pairs: dict[str, list[tuple[dict[str, Any], np.ndarray, np.ndarray]]] = {}
    for cell, paths, task in items:
        if task.human is None:
            cell["status"] = NO_HUMAN
            continue
        for space, planned in paths.items():
            if np.isfinite(planned).all():
                pairs.setdefault(space, []).append((cell, planned, task.human[space]))
    for space, group in pairs.items():
        plans, humans = [p for _, p, _ in group], [h for _, _, h in group]
        for basis in BASES:
            values = path_metrics.path_metrics_many(plans, humans, by=BY[basis])
            for n, (cell, _, _) in enumerate(group):
                for m in METRICS:
                    cell[metric_key(m, basis, space)] = _finite(getattr(values, m)[n])


def _failed(cell: dict[str, Any], problem: str) -> dict[str, Any]:
    cell.update(status=FAILED, problem=problem)
    return cell


def _record_adjustment(cell: dict[str, Any], task: TaskCase, made: dict[str, Plan]) -> None:
    """The plan adjustment of a cell's camera plans: most re-warps, and whether every camera met
    the waypoints (only for tasks that have waypoints)."""
    cell["ipa_iterations"] = max(p.ipa_iterations for p in made.values())
    if len(task.scene.waypoints.get("left", ())):
        cell["waypoint_hit"] = all(bool(p.waypoints_met.all()) for p in made.values())


def _score(template: Template, task: TaskCase) -> TemplateScore:
    """The selection score of the template for the task, its correspondences per camera."""
    score = score_template(template, task.scene)
    if score.usable:
        score.problem = camera_mismatch(template.scene.calibration, task.scene.calibration)
    return score


def _start(scene: Scene, camera: str, hand: int) -> np.ndarray | None:
    point = np.asarray(scene.start[camera], float)[hand]
    return point if np.isfinite(point).all() else None


def _triangulate_many(
    pairs: Sequence[tuple[np.ndarray, np.ndarray, Scene]], *, grid: float | None = None
) -> list[np.ndarray]:
    """3-D points (metres) of many runs of (left, right) points, each in its scene, one call for
    all runs of scenes with the same cameras. ``grid`` None: single points (``triangulate``);
    otherwise the runs are lattice plans of that step (``triangulate_path``, the runs padded
    with NaN to one length as its columns, which it smooths and triangulates separately)."""
    groups: dict[bytes, list[int]] = {}
    for n, (_, _, scene) in enumerate(pairs):
        cal = scene.calibration
        groups.setdefault(cal.left.P.tobytes() + cal.right.P.tobytes(), []).append(n)
    out: list[np.ndarray] = [np.empty((0, 3))] * len(pairs)
    for group in groups.values():
        left, right = ([pairs[n][c] for n in group] for c in (0, 1))
        stereo = pairs[group[0]][2].calibration
        if grid is None:
            xyz, _ = triangulate(np.concatenate(left), np.concatenate(right), stereo)
            ends = np.cumsum([len(p) for p in left])[:-1]
            parts = np.split(xyz, ends)
        else:
            xyz, _ = triangulate_path(_columns(left), _columns(right), stereo, grid=grid)
            parts = [xyz[: len(p), k] for k, p in enumerate(left)]
        for n, part in zip(group, parts, strict=True):
            out[n] = part
    return out


def _columns(runs: Sequence[np.ndarray]) -> np.ndarray:
    """Runs (p_k, 2) as the columns of one (max p_k, k, 2) array, padded with NaN."""
    stacked = np.full((max(len(r) for r in runs), len(runs), 2), np.nan)
    for k, run in enumerate(runs):
        stacked[: len(run), k] = run
    return stacked


def _with_3d(
    items: Sequence[tuple[dict[str, np.ndarray], Scene]], grid: float
) -> list[dict[str, np.ndarray]]:
    """Per-camera hand plans on a ``grid``-px lattice plus their 3-D path in mm (steps correspond
    across cameras)."""
    xyz = _triangulate_many(
        [(paths["left"], paths["right"], scene) for paths, scene in items], grid=grid
    )
    return [{**paths, "3d": x * MM} for (paths, _), x in zip(items, xyz, strict=True)]


def template_row(
    template: Template, tasks: Sequence[TaskCase], options: StudyOptions
) -> tuple[list[dict[str, Any]], list[tuple[int, int, np.ndarray]]]:
    """Cells of one template against every task: its single-template plans and the baseline."""
    hand = hand_index(template.marker_names)
    scores = [_score(template, task) for task in tasks]
    usable = [j for j, s in enumerate(scores) if s.usable]
    cells = []
    for task, score in zip(tasks, scores, strict=True):
        cell = _base_cell(template, task, "tpi")
        cell["score"] = score.score if score.usable else None
        cells.append(cell if score.usable else _failed(cell, score.problem))
    plans: dict[str, list] = {}
    for camera in CAMERAS:
        corr = [scores[j].cameras[camera].correspondence for j in usable]
        plans[camera] = (
            imitate_batch(
                [template.paths[camera][:, hand]] * len(usable),
                [c.template_points for c in corr],
                [c.task_points for c in corr],
                waypoints=[waypoints_in(tasks[j].scene, camera) for j in usable],
                obstacles=[obstacles_in(tasks[j].scene, camera) for j in usable],
                starts=[_start(tasks[j].scene, camera, hand) for j in usable],
                **options.planner(),
            )
            if usable
            else []
        )
    kept, planned = [], []
    for n, j in enumerate(usable):
        task, cell = tasks[j], cells[j]
        made = {c: plans[c][n] for c in CAMERAS}
        _record_adjustment(cell, task, made)
        planned.append(({c: made[c].path for c in CAMERAS}, task.scene))
        if options.plan_paths:
            kept.append((template.labels.experiment, task.labels.experiment, made["left"].path))
    with_3d = _with_3d(planned, options.grid)
    measured = [(cells[j], paths, tasks[j]) for j, paths in zip(usable, with_3d, strict=True)]
    if options.baseline and dmp_available():
        baseline, more = _baseline_row(template, tasks, scores, usable)
        cells += baseline
        measured += more
    _measure(measured)
    return cells, kept


def dmp_available() -> bool:
    """True when the ``bench`` extra (movement_primitives) is installed."""
    try:
        import movement_primitives.dmp  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class LinearDMP:
    """A DMP imitating one path, evaluated for any start and goal by superposition.

    The DMP's transformation system is linear in (start, goal) for fixed weights, dimension by
    dimension, so three ``open_loop`` runs (as imitated, start + 1, goal + 1) give every other
    start and goal exactly: Y = Y₀ + a(t)·Δstart + b(t)·Δgoal.
    """

    start: np.ndarray  # (d,)
    goal: np.ndarray  # (d,)
    base: np.ndarray  # (p, d)
    per_start: np.ndarray  # (p, d)
    per_goal: np.ndarray  # (p, d)

    @classmethod
    def imitate(cls, path: np.ndarray, dt: float) -> LinearDMP:
        """Imitate ``path`` (p, d) sampled every ``dt`` seconds (movement_primitives ``DMP``)."""
        from movement_primitives.dmp import DMP

        path = np.asarray(path, float)
        p, d = path.shape
        duration = dt * (p - 1)
        dmp = DMP(n_dims=d, execution_time=duration, dt=dt, n_weights_per_dim=20, int_dt=dt / 10)
        dmp.imitate(np.linspace(0.0, duration, p), path)
        start, goal = path[0], path[-1]

        def run(y0: np.ndarray, g: np.ndarray) -> np.ndarray:
            dmp.configure(start_y=y0, goal_y=g)
            return dmp.open_loop()[1][:p]

        base = run(start, goal)
        ones = np.ones(d)
        return cls(
            start, goal, base, run(start + ones, goal) - base, run(start, goal + ones) - base
        )

    def __call__(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The DMP path (p, d) from ``start`` to ``goal``."""
        return (
            self.base + self.per_start * (start - self.start) + self.per_goal * (goal - self.goal)
        )


def task_goal(template_end: np.ndarray, score: TemplateScore, camera: str) -> np.ndarray:
    """The template's end point moved with the target: by the mean displacement of its matches."""
    corr = score.cameras[camera].correspondence
    target = corr.roles == int(Role.TARGET)
    if not target.any():
        return np.asarray(template_end, float)
    shift = (corr.task_points[target] - corr.template_points[target]).mean(0)
    return np.asarray(template_end, float) + shift


def _baseline_row(
    template: Template, tasks: Sequence[TaskCase], scores: list[TemplateScore], usable: list[int]
) -> tuple[list[dict[str, Any]], list[Measured]]:
    """DMP cells: imitate the template's 3-D hand path, start at the task's rest hand, goal at the
    template's end moved with the target (per camera, triangulated); projected for the images.
    Returns the cells and those still to be measured."""
    hand = hand_index(template.marker_names)
    dt = float(np.median(np.diff(template.stamps))) * 1e-9 if len(template.stamps) > 1 else 0.05
    dmp = LinearDMP.imitate(template.path_3d[:, hand], dt)
    ends = {
        j: [task_goal(template.paths[c][-1, hand], scores[j], c)[None] for c in CAMERAS]
        for j in usable
    }
    goals = dict(
        zip(ends, _triangulate_many([(*e, tasks[j].scene) for j, e in ends.items()]), strict=True)
    )
    cells, measured = [], []
    for j, task in enumerate(tasks):
        cell = _base_cell(template, task, "dmp")
        if j not in goals:
            cells.append(_failed(cell, scores[j].problem))
            continue
        goal = goals[j]
        start = np.asarray(task.scene.start_3d, float)[hand]
        if not (np.isfinite(goal).all() and np.isfinite(start).all()):
            cells.append(_failed(cell, "dmp: the task start or goal does not triangulate"))
            continue
        xyz = dmp(start, goal[0])
        cals = task.scene.calibration.cameras
        paths = {c: project(xyz, cals[c]) for c in CAMERAS}
        paths["3d"] = xyz * MM
        measured.append((cell, paths, task))
        cells.append(cell)
    return cells, measured


def fused_cell(
    task: TaskCase, templates: Sequence[Template], options: StudyOptions
) -> dict[str, Any]:
    """The fused plan of ``task`` from ``templates`` (the K best), weighted by their scores."""
    best = templates[0]
    cell = _base_cell(best, task, "fused")
    cell["template"] = "+".join(t.id for t in templates)
    scores = [_score(t, task) for t in templates]
    if not all(s.usable for s in scores):
        return _failed(cell, next(s.problem for s in scores if not s.usable))
    weights = [s.score for s in scores]
    cell["score"] = float(np.mean(weights))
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
                **options.planner(),
            )
    except TpiError as exc:
        return _failed(cell, f"fusion: {exc}")
    steps = min(len(p.path) for p in made.values())
    _record_adjustment(cell, task, made)
    steps_made = {c: p.path[:steps] for c, p in made.items()}
    paths = _with_3d([(steps_made, task.scene)], options.grid)[0]
    _measure([(cell, paths, task)])
    return cell


# -- workers -------------------------------------------------------------------------------------

_TASKS: list[TaskCase] = []


def _init_worker(tasks: list[TaskCase]) -> None:
    """Process pool initialiser: the task scenes, sent once per worker, and one BLAS thread.

    The pool already puts one worker on each core; BLAS threads on top of that only contend
    (an 80x80 ``eigh`` of the smoother took 30-64 ms threaded against 0.35 ms on one thread).
    """
    threadpool_limits(1, user_api="blas")
    _TASKS[:] = tasks


def run_rows(
    index: int, templates: list[Template], tasks: list[TaskCase] | None, options: StudyOptions
) -> Chunk:
    """One chunk of template rows (``tasks`` None: the worker's initialised tasks)."""
    tasks = _TASKS if tasks is None else tasks
    chunk = Chunk(index, [])
    for template in templates:
        cells, kept = template_row(template, tasks, options)
        chunk.cells += cells
        chunk.plans += [(a, b, p.astype(np.float32)) for a, b, p in kept]
    return chunk


def run_fused(
    index: int,
    jobs: list[tuple[int, list[Template]]],
    tasks: list[TaskCase] | None,
    options: StudyOptions,
) -> Chunk:
    """One chunk of fused plans: (task index, its K templates) per job."""
    tasks = _TASKS if tasks is None else tasks
    return Chunk(index, [fused_cell(tasks[j], ts, options) for j, ts in jobs])


# -- the study -----------------------------------------------------------------------------------


@dataclass
class StudyResult:
    """Where a study's cells went and how many there are."""

    cells_path: Path
    plans_path: Path | None
    templates: int
    tasks: int
    cells: int
    chunks: int


Progress = Callable[[int, int], None]
"""Called with (template rows or fused tasks done, total) as chunks arrive."""


class _Runner:
    """Submit chunk functions locally (process pool or in-process) or to a Dask client."""

    def __init__(self, tasks: list[TaskCase], workers: int, scheduler: str | None) -> None:
        self.client = self.cluster = self.pool = None
        self.tasks_arg: Any = None
        if scheduler:
            self._dask(tasks, scheduler)
        elif workers > 1:
            self.pool = ProcessPoolExecutor(workers, initializer=_init_worker, initargs=(tasks,))
        else:
            self.tasks_arg = tasks

    def _dask(self, tasks: list[TaskCase], scheduler: str) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise TpiError(
                "--scheduler needs dask.distributed: pip install 'tpi-logs[dask]'"
            ) from None
        if scheduler == "local":
            self.cluster = LocalCluster(
                n_workers=os.cpu_count() or 1, threads_per_worker=1, dashboard_address=None
            )
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(scheduler, timeout=10)
            except OSError as exc:
                raise TpiError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        self.tasks_arg = self.client.scatter(tasks, broadcast=True)

    def map(
        self, fn: Callable[..., Chunk], jobs: list[tuple], options: StudyOptions
    ) -> Iterator[Chunk]:
        """Yield each job's ``Chunk`` as it completes."""
        if self.client is not None:
            from dask.distributed import as_completed as dask_completed

            futures = [
                self.client.submit(fn, i, job, self.tasks_arg, options, pure=False)
                for i, job in enumerate(jobs)
            ]
            for future in dask_completed(futures):
                yield future.result()
        elif self.pool is not None:
            futures = [self.pool.submit(fn, i, job, None, options) for i, job in enumerate(jobs)]
            for future in as_completed(futures):
                yield future.result()
        else:
            for i, job in enumerate(jobs):
                yield fn(i, job, self.tasks_arg, options)

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def chunked(items: Sequence[Any], size: int) -> list[list[Any]]:
    """``items`` cut into consecutive chunks of ``size`` (the last may be shorter)."""
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


def run_study(
    template_ids: Sequence[str],
    load: Callable[[str], Template],
    tasks: list[TaskCase],
    work_dir: Path,
    options: StudyOptions | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    chunk_rows: int | None = None,
    progress: Progress | None = None,
) -> StudyResult:
    """Run the study and write ``work_dir/cells.jsonl`` (and ``plans.npz``), chunk order.

    ``load`` fetches a template by id (the store's ``get``), so only the templates of the chunks
    in flight are in memory. ``workers`` defaults to the machine's cores; ``scheduler`` is a Dask
    scheduler address or ``"local"`` (a ``LocalCluster``). Deterministic whatever the schedule.
    """
    options = options or StudyOptions()
    if not template_ids:
        raise TpiError("the template store is empty: run `tpi-logs ingest` first")
    if not tasks:
        raise TpiError("no task scenes to evaluate")
    workers = workers or os.cpu_count() or 1
    # small chunks: a worker that finishes early takes the next, so none idles for long at the end
    size = chunk_rows or max(1, math.ceil(len(template_ids) / (32 * workers)))
    parts = work_dir / "parts"
    shutil.rmtree(parts, ignore_errors=True)
    parts.mkdir(parents=True)
    row_jobs = [[load(i) for i in ids] for ids in chunked(list(template_ids), size)]
    runner = _Runner(tasks, workers, scheduler)
    done, total = 0, len(template_ids) + (len(tasks) if options.fuse > 1 else 0)
    try:
        for chunk in runner.map(run_rows, row_jobs, options):
            _write_part(parts / f"rows-{chunk.index:06d}.jsonl", chunk.cells)
            _write_plans(parts / f"plans-{chunk.index:06d}.npz", chunk.plans)
            done += len(row_jobs[chunk.index])
            if progress:
                progress(done, total)
        del row_jobs
        if options.fuse > 1:
            order = {name: n for n, name in enumerate(template_ids)}
            fuse_jobs = chunked(_fusion_jobs(parts, tasks, options.fuse, order, load), size)
            for chunk in runner.map(run_fused, fuse_jobs, options):
                _write_part(parts / f"fused-{chunk.index:06d}.jsonl", chunk.cells)
                done += len(fuse_jobs[chunk.index])
                if progress:
                    progress(done, total)
    finally:
        runner.close()
    cells_path = work_dir / "cells.jsonl"
    count = _join(
        sorted(parts.glob("rows-*.jsonl")) + sorted(parts.glob("fused-*.jsonl")), cells_path
    )
    plans_path = _join_plans(sorted(parts.glob("plans-*.npz")), work_dir / "plans.npz")
    shutil.rmtree(parts, ignore_errors=True)
    return StudyResult(
        cells_path,
        plans_path,
        len(template_ids),
        len(tasks),
        count,
        math.ceil(len(template_ids) / size),
    )


def _write_part(path: Path, cells: list[dict[str, Any]]) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as f:
        for cell in cells:
            f.write(json.dumps(cell, allow_nan=False) + "\n")


def _write_plans(path: Path, plans: list[tuple[int, int, np.ndarray]]) -> None:
    if not plans:
        return
    lengths = np.array([len(p) for _, _, p in plans])
    with atomic_path(path) as tmp:
        np.savez(
            tmp,
            experiments=np.array([(a, b) for a, b, _ in plans], dtype=np.int16),
            lengths=lengths,
            points=np.concatenate([p for _, _, p in plans]),
        )


def _join(parts: list[Path], out: Path) -> int:
    """Concatenate JSONL parts into ``out`` (temp file + rename); returns the number of lines."""
    count = 0
    with atomic_path(out) as tmp, open(tmp, "w", encoding="utf-8") as f:
        for part in parts:
            with open(part, encoding="utf-8") as src:
                for line in src:
                    f.write(line)
                    count += 1
    return count


def _join_plans(parts: list[Path], out: Path) -> Path | None:
    """All left-camera plans in one ``npz`` (experiments (n, 2) in/out, lengths, points)."""
    if not parts:
        return None
    loaded = [np.load(p) for p in parts]
    with atomic_path(out) as tmp:
        np.savez(
            tmp,
            **{
                k: np.concatenate([z[k] for z in loaded])
                for k in ("experiments", "lengths", "points")
            },
        )
    return out


def _fusion_jobs(
    parts: Path,
    tasks: list[TaskCase],
    k: int,
    order: dict[str, int],
    load: Callable[[str], Template],
) -> list[tuple[int, list[Template]]]:
    """Per task: the ``k`` best-scored usable templates other than its own demonstration.

    Ties go to the template listed first, so the choice is deterministic."""
    index = {t.name: j for j, t in enumerate(tasks)}
    best: dict[int, list[tuple[float, str]]] = {j: [] for j in range(len(tasks))}
    for path in sorted(parts.glob("rows-*.jsonl")):
        for cell in read_cells(path):
            j = index[cell["task"]]
            if cell["method"] != "tpi" or cell["score"] is None or cell["template"] == tasks[j].own:
                continue
            heap = best[j]
            item = (cell["score"], -order[cell["template"]])
            if len(heap) < k:
                heapq.heappush(heap, item)
            else:
                heapq.heappushpop(heap, item)
    names = list(order)
    jobs = []
    for j, heap in best.items():
        ids = [names[-neg] for _, neg in sorted(heap, reverse=True)]
        if ids:
            jobs.append((j, [load(i) for i in ids]))
    return jobs


def iter_plans(path: Path) -> Iterator[tuple[int, int, np.ndarray]]:
    """(input experiment, output experiment, left-camera hand plan) from ``plans.npz``."""
    with np.load(path) as z:
        ends = np.cumsum(z["lengths"])
        points = z["points"]
        for (a, b), end, n in zip(z["experiments"], ends, z["lengths"], strict=True):
            yield int(a), int(b), points[end - n : end]


# -- the command ---------------------------------------------------------------------------------


@dataclass
class Evaluation:
    """One ``tpi-logs evaluate`` run: the grouped results, the files written, the run time."""

    summary: Summary
    study: StudyResult
    files: list[Path]
    seconds: float
    warnings: list[str]


def task_cases(paths: Sequence[Path]) -> list[TaskCase]:
    """Task scenes read from logs; a log whose arm never moves has no human path."""
    from tpi_logs.ingest.build import read_scene
    from tpi_logs.ingest.paths import find_logs

    cases = []
    for path in find_logs(paths):
        scene, track, labels = read_scene(path)
        human = None
        if track is not None:
            human = _hand_paths(track.paths, track.path_3d, hand_index(track.marker_names))
        cases.append(TaskCase(str(path), labels, scene, human))
    return cases


def evaluate(
    store_path: Path,
    out_dir: Path,
    options: StudyOptions | None = None,
    *,
    task_paths: Sequence[Path] = (),
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
    plots: bool = True,
) -> Evaluation:
    """The study on a store, its report in ``out_dir`` (see ``run_study`` and ``write_report``)."""
    import time

    from tpi_logs.evaluation.plots import figure3, heatmaps
    from tpi_logs.evaluation.report import write_report
    from tpi_logs.store import TemplateStore

    clock = time.perf_counter()
    options = options or StudyOptions()
    warnings: list[str] = []
    with TemplateStore(store_path, create=False) as store:
        ids = [s.id for s in store.summaries()]
        if not ids:
            raise TpiError(
                f"{store_path}: the template store is empty (run `tpi-logs ingest` first)"
            )
        tasks = task_cases(task_paths) if task_paths else cases_of_templates(store.load_all())
        if len(ids) == 1:
            warnings.append(
                "only one template in the store: the matrix is its self-mapping alone"
                + ("; --fuse needs other templates" if options.fuse > 1 else "")
            )
        blind = sum(t.human is None for t in tasks)
        if blind:
            warnings.append(
                f"{blind} of {len(tasks)} task(s) have no human path: "
                "plans are made, their metrics are marked missing"
            )
        if options.baseline and not dmp_available():
            warnings.append("no DMP baseline: install the bench extra (movement_primitives)")
        out_dir.mkdir(parents=True, exist_ok=True)
        study = run_study(
            ids,
            store.get,
            tasks,
            out_dir,
            options,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
        )
    summary = write_report(study.cells_path, out_dir)
    files = [study.cells_path, *(out_dir / n for n in REPORT_FILES)]
    if plots:
        for space in ("left", "3d"):
            for basis in BASES:
                files += heatmaps(summary, out_dir, space=space, basis=basis)
        if study.plans_path is not None:
            human = [(t.labels.experiment, t.human["left"]) for t in tasks if t.human is not None]
            left = tasks[0].scene.calibration.left
            files.append(
                figure3(
                    human,
                    iter_plans(study.plans_path),
                    out_dir / "fig3_paths.png",
                    image_size=(left.width, left.height),
                )
            )
    return Evaluation(summary, study, files, time.perf_counter() - clock, warnings)
