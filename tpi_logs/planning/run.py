"""One ``plan`` call end to end: read the task and the store, plan (pure), write the output log.

Every input problem is checked before any output is opened, so a failing call leaves nothing.
"""

from __future__ import annotations

import time
import warnings
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

from threadpoolctl import threadpool_limits

from tpi_logs import compiled
from tpi_logs.errors import NoTemplateError
from tpi_logs.ingest.build import SceneWarning, read_log, task_scene_of
from tpi_logs.ingest.config import IngestConfig
from tpi_logs.ingest.discover import StreamSet
from tpi_logs.ingest.reduce import Track
from tpi_logs.logs.read import LogReader
from tpi_logs.planning.task import PlanOptions, TaskPlan, plan_task
from tpi_logs.planning.writeback import check_output, default_output, write_planned_log
from tpi_logs.store import TemplateStore
from tpi_logs.template import Labels, Scene, Template

FEW_PLANS = 8
"""Templates planned (``top``, ``fuse``) up to which a call plans on the numpy path: the plans
there (the compiled kernels' oracle: the same routes, coordinates within 1e-9) cost less than
numba's import and loading the kernels (~0.5 s of CPU)."""


@dataclass
class PlanRun:
    """What one ``plan`` call did: the plan, where it went, how long each stage took (s)."""

    task_path: Path
    out_path: Path
    plan: TaskPlan
    labels: Labels
    human: bool  # the task log held a demonstration, so the plan has metrics
    timings: dict[str, float] = field(default_factory=dict)  # reading, matching, planning, writing


@dataclass
class TaskInput:
    """A task log read: its scene, the human motion in it (if any), labels, first stamp, and
    the topics it was read from (``streams.side_by_side``: both cameras in one topic's frames)."""

    scene: Scene
    human: Track | None
    labels: Labels
    t_start: int
    streams: StreamSet
    notes: list[str] = field(default_factory=list)  # what reading the scene warned about


def read_task(task_path: Path, config: IngestConfig | None = None) -> TaskInput:
    """The task scene (and human motion) of a log, with the stamp the plan's timeline starts at.

    ``config`` selects the log's topics, calibration and marker colours as for ingest; only
    the hand must be seen (``read_scene``).
    """
    config = config or IngestConfig()
    hand = config.stream.marker_names[config.stream.hand]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SceneWarning)
        reading = read_log(Path(task_path), config, essential=(hand,))
        scene, human, labels = task_scene_of(reading)
    with LogReader(Path(task_path)) as reader:
        t_start = reader.start_ns
    notes = [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]
    for other in (w for w in caught if not issubclass(w.category, SceneWarning)):
        warnings.warn_explicit(other.message, other.category, other.filename, other.lineno)
    return TaskInput(scene, human, labels, t_start, reading.streams, notes)


def load_templates(store_path: Path, template_id: str | None = None) -> list[Template]:
    """The named template, or every template of the store; a missing or empty store is an error."""
    with TemplateStore(store_path, create=False) as store:
        if template_id:
            return [store.get(template_id)]
        templates = store.load_all()
    if not templates:
        raise NoTemplateError(
            f"{store_path}: the template store is empty; ingest demonstrations into it first"
        )
    return templates


def run_plan(
    task_path: Path,
    store_path: Path,
    options: PlanOptions | None = None,
    *,
    template_id: str | None = None,
    out_path: Path | None = None,
    force: bool = False,
    config: IngestConfig | None = None,
) -> PlanRun:
    """Plan ``task_path`` from the store and write the planned log (see ``tpi-logs plan``).

    Its linear algebra (matrices of a few hundred entries a side) runs on one BLAS thread:
    OpenBLAS's threads cost more than they save there (an eigen-decomposition of 63 x 63:
    ~0.5 ms of CPU on one thread, ~40 ms with two on a busy machine).
    """
    with threadpool_limits(1, user_api="blas"):
        return _run_plan(task_path, store_path, options, template_id, out_path, force, config)


def _run_plan(
    task_path: Path,
    store_path: Path,
    options: PlanOptions | None,
    template_id: str | None,
    out_path: Path | None,
    force: bool,
    config: IngestConfig | None,
) -> PlanRun:
    task_path = Path(task_path)
    options = options or PlanOptions()
    options.check()
    out_path = Path(out_path) if out_path is not None else default_output(task_path)
    check_output(task_path, out_path, force=force)
    few = max(options.top, options.fuse) <= FEW_PLANS
    if not few:
        compiled.ready()  # the planner's kernels load from numba's cache while the task is read
    clock = time.perf_counter()
    templates = load_templates(Path(store_path), template_id)
    task = read_task(task_path, config)
    reading = time.perf_counter() - clock
    if not few:
        compiled.ready(wait=True)  # the plans made by the kernels whatever the load
    try:
        with compiled.numpy_paths() if few else nullcontext():
            plan = plan_task(task.scene, templates, options, t_start=task.t_start, human=task.human)
    except NoTemplateError as exc:  # name the task: the store is named where it is the cause
        raise NoTemplateError(f"{task_path}: {exc}") from None
    plan.warnings[:0] = task.notes
    for made in (plan, *plan.alternatives):  # the task's frames, whichever template planned
        made.side_by_side = task.streams.side_by_side
    if template_id and max(options.top, options.fuse) > 1:
        plan.warnings.append(f"template {template_id}: only that template, no top or fuse")
    clock = time.perf_counter()
    write_planned_log(task_path, out_path, plan, force=force)
    timings = {"reading": reading, **plan.timings, "writing": time.perf_counter() - clock}
    return PlanRun(task_path, out_path, plan, task.labels, task.human is not None, timings)
