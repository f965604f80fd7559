"""``tpi-logs evaluate``: the study on a store, its report, tables and plots in one folder."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from tpi_logs.choices import BASES
from tpi_logs.errors import InvalidArgumentError, NoTemplateError
from tpi_logs.evaluation.baseline import dmp_available
from tpi_logs.evaluation.cases import StudyOptions, cases_of_templates, task_cases
from tpi_logs.evaluation.document import write_documents
from tpi_logs.evaluation.parts import iter_plans
from tpi_logs.evaluation.report import REPORT_FILES, Summary, write_report
from tpi_logs.evaluation.study import Progress, StudyResult, run_study

MAX_WORKERS = 1024
"""Most local worker processes ``workers`` may ask for."""


@dataclass
class Evaluation:
    """One ``tpi-logs evaluate`` run: the grouped results, the files written, the run time."""

    summary: Summary
    study: StudyResult
    files: list[Path]
    seconds: float
    warnings: list[str]


def evaluate(
    store_path: Path,
    out_dir: Path,
    options: StudyOptions | None = None,
    *,
    task_paths: Sequence[Path] = (),
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
    phase: Callable[[str], None] | None = None,
    plots: bool = True,
) -> Evaluation:
    """The study on a store, its report in ``out_dir`` (see ``run_study`` and ``write_report``).

    ``progress(done, total)`` follows the cells; ``phase(words)`` is told when the report
    phase starts (tables, plots, documents: seconds without a cell count).
    """
    from tpi_logs.evaluation.plots import figure3, heatmaps
    from tpi_logs.store import TemplateStore

    clock = time.perf_counter()
    options = options or StudyOptions()
    options.check()
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise InvalidArgumentError(
            f"workers {workers}: must be between 1 and {MAX_WORKERS}", argument="workers"
        )
    warnings: list[str] = []
    with TemplateStore(store_path, create=False) as store:
        ids = [s.id for s in store.summaries()]
        if not ids:
            raise NoTemplateError(
                f"{store_path}: the template store is empty; ingest demonstrations into it first"
            )
        tasks = task_cases(task_paths) if task_paths else cases_of_templates(store.load_all())
        if len(ids) == 1:
            warnings.append(
                "only one template in the store: the matrix is its self-mapping alone"
                + ("; fusion needs other templates" if options.fuse > 1 else "")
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
    if phase is not None:
        phase("writing the report and plots")
    summary = write_report(study.cells_path, out_dir)
    files = [study.cells_path, *(out_dir / n for n in REPORT_FILES)]
    figures: list[Path] = []
    if plots:
        for space in ("left", "3d"):
            for basis in BASES:
                figures += heatmaps(summary, out_dir, space=space, basis=basis)
        if study.plans_path is not None:
            human = [(t.labels.experiment, t.human["left"]) for t in tasks if t.human is not None]
            left = tasks[0].scene.calibration.left
            figures.append(
                figure3(
                    human,
                    iter_plans(study.plans_path),
                    out_dir / "fig3_paths.png",
                    image_size=(left.width, left.height),
                )
            )
    write_documents(summary, out_dir, figures=figures, notes=warnings)
    files += figures
    return Evaluation(summary, study, files, time.perf_counter() - clock, warnings)
