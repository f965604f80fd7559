"""``tpi-logs evaluate``: the study on a store, its report, tables and plots in one folder."""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from tpi_logs.atomic import atomic_path, check_output
from tpi_logs.choices import BASES, METRICS
from tpi_logs.errors import InvalidArgumentError, NoTemplateError
from tpi_logs.evaluation.baseline import dmp_available
from tpi_logs.evaluation.cases import StudyOptions, TaskCase, cases_of_templates, task_cases
from tpi_logs.evaluation.document import write_documents
from tpi_logs.evaluation.report import REPORT_FILES, Summariser, Summary, write_summary_json
from tpi_logs.evaluation.runner import open_executor
from tpi_logs.evaluation.study import Progress, StudyResult, run_study
from tpi_logs.lifetime import terminate_on_signals

MANIFEST = "manifest.json"
"""Written last into an evaluation folder: it marks a complete run and lists its files."""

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
    force: bool = False,
) -> Evaluation:
    """The study on a store, its report in ``out_dir`` (see ``run_study`` and ``write_report``).

    ``progress(done, total)`` follows the cells; ``phase(words)`` is told when the report
    phase starts (tables, plots, documents: seconds without a cell count).

    The whole output set is written into a new folder beside ``out_dir`` and swapped in at the
    end (:mod:`tpi_logs.atomic`), with a :data:`MANIFEST` of its files written last: a killed
    run leaves the previous set untouched, never a mix. An existing ``out_dir`` is replaced
    when it is empty, or with ``force`` when it is an earlier evaluation (its manifest lists
    everything in it); any other folder is refused.
    """
    from tpi_logs.store import TemplateStore

    clock = time.perf_counter()
    options = options or StudyOptions()
    options.check()
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise InvalidArgumentError(
            f"workers {workers}: must be between 1 and {MAX_WORKERS}", argument="workers"
        )
    warnings: list[str] = []
    out_dir = Path(out_dir)
    overwrite = force or _empty_folder(out_dir)
    check_output(out_dir, overwrite=overwrite, replaceable=is_evaluation)  # before any work
    with TemplateStore(store_path, create=False) as store:
        ids = [s.id for s in store.summaries()]
        if not ids:
            raise NoTemplateError(
                f"{store_path}: the template store is empty; ingest demonstrations into it first"
            )
        load = store.get
        if task_paths:
            tasks = task_cases(task_paths)
        else:  # every template is in memory already as a task: the rows take those
            templates = {t.id: t for t in store.load_all()}
            tasks, load = cases_of_templates(list(templates.values())), templates.__getitem__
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
        with (
            terminate_on_signals(),  # SIGTERM unwinds: the workers stop, the temporary goes
            atomic_path(out_dir, overwrite=overwrite, replaceable=is_evaluation) as work,
        ):
            work.mkdir()
            summariser = Summariser()
            drawing = _Preload(plots)
            study = run_study(
                ids,
                load,
                tasks,
                work,
                options,
                workers=workers,
                scheduler=scheduler,
                progress=drawing.after(progress),
                tables=True,
                cells=summariser.add_all,
            )
            if phase is not None:
                phase("writing the report and plots")
            drawing.join()
            plotters = 1 if scheduler else workers or os.cpu_count() or 1  # local processes
            summary, files = _write_report(summariser.summary(), study=study, tasks=tasks,
                                           out_dir=work, plots=plots, warnings=warnings,
                                           workers=plotters)  # fmt: skip
    moved = {p: out_dir / p.relative_to(work) for p in files}
    study = replace(
        study,
        cells_path=out_dir / study.cells_path.relative_to(work),
        plans_path=out_dir / study.plans_path.relative_to(work) if study.plans_path else None,
    )
    return Evaluation(
        summary, study, [moved[p] for p in files], time.perf_counter() - clock, warnings
    )


def _empty_folder(path: Path) -> bool:
    return path.is_dir() and not path.is_symlink() and not any(path.iterdir())


def is_evaluation(folder: Path) -> bool:
    """Whether ``folder`` is a complete evaluation and nothing else: its manifest names every
    entry in it (so a file the user added makes it a folder of another kind)."""
    try:
        listed = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))["files"]
        present = {p.name for p in folder.iterdir()}
    except (OSError, ValueError, KeyError, TypeError):
        return _empty_folder(folder)
    return isinstance(listed, list) and present <= {MANIFEST, *map(str, listed)}


class _Preload:
    """matplotlib imported and its fonts loaded (``plots.warm_up``) in a thread of this process
    while the study's workers run, started once they exist (after the first chunk: a fork never
    sees an import half done), so that neither this process nor the plotting workers forked
    from it later pay for it after the study."""

    def __init__(self, plots: bool) -> None:
        self.wanted, self.thread = plots, None

    def after(self, progress: Progress | None) -> Progress:
        def told(done: int, total: int) -> None:
            if self.wanted and self.thread is None:
                from tpi_logs.evaluation.plots import warm_up

                self.thread = threading.Thread(target=warm_up, name="tpi_logs.plots", daemon=True)
                self.thread.start()
            if progress is not None:
                progress(done, total)

        return told

    def join(self) -> None:
        if self.thread is not None:
            self.thread.join()


def _write_report(
    summary: Summary,
    study: StudyResult,
    tasks: list[TaskCase],
    out_dir: Path,
    plots: bool,
    warnings: list[str],
    workers: int,
) -> tuple[Summary, list[Path]]:
    """``summary.json``, plots, documents and (last) the manifest of the study in ``out_dir``
    (the matrix files are the study's: ``run_study(tables=True)``).

    With ``workers`` > 1 the heatmaps and Fig. 3 are drawn by other processes (matplotlib
    imported before they are forked, so none imports it again)."""
    from tpi_logs.evaluation import plots as figures_of

    cells, plans = study.cells_path, study.plans_path
    workers = max(1, min(workers, 16))
    write_summary_json(summary, out_dir)
    if plots and workers > 1:
        figures_of.load_matplotlib()
    with open_executor(None, workers=workers) as (executor, _, _):
        fig3 = None
        if plots and plans is not None:
            left = tasks[0].scene.calibration.left
            human = [(t.labels.experiment, t.human["left"]) for t in tasks if t.human is not None]
            fig3 = executor.submit(figures_of.figure3_file, human, plans,
                                   out_dir / "fig3_paths.png",
                                   image_size=(left.width, left.height))  # fmt: skip
        heatmaps = [
            executor.submit(figures_of.heatmap, summary, out_dir, m, space=space, basis=basis)
            for space in (("left", "3d") if plots else ())
            for basis in BASES
            for m in METRICS
        ]
        figures = [f.result() for f in heatmaps] + ([fig3.result()] if fig3 else [])
    files = [cells, *(out_dir / n for n in REPORT_FILES)]
    write_documents(summary, out_dir, figures=figures, notes=warnings)
    files += figures
    listed = sorted(p.name for p in out_dir.iterdir())
    (out_dir / MANIFEST).write_text(
        json.dumps({"complete": True, "files": listed}, indent=1) + "\n", encoding="utf-8"
    )
    return summary, files
