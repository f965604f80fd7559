"""``tpi-logs evaluate``: the study on a store, its report, tables and plots in one folder."""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, replace
from itertools import product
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
    check_output(out_dir, overwrite=overwrite, replaceable=is_evaluation, folder=True)  # first
    plotters = 1 if scheduler else workers or os.cpu_count() or 1  # local processes
    with (
        _figure_pool(plots, plotters) as figure_pool,  # first: its warm-up overlaps the rest
        TemplateStore(store_path, create=False) as store,
    ):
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
            atomic_path(
                out_dir, overwrite=overwrite, replaceable=is_evaluation, folder=True
            ) as work,
        ):
            work.mkdir()
            summariser = Summariser()
            with _Figures(plots, figure_pool, tasks, work, summariser) as drawing:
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
                    rows_done=drawing.start,
                )
                if phase is not None:
                    phase("writing the report and plots")
                summary, files = _write_report(summariser.summary(), study, work, drawing,
                                               warnings)  # fmt: skip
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


@contextmanager
def _figure_pool(plots: bool, workers: int) -> Iterator[Executor | None]:
    """A process pool for the figures when there are several processes (else None), its
    workers started now: each imports matplotlib and loads its fonts (``plots.figure_worker``,
    at a low priority) while this process reads the store, imports the DMP and loads the
    compiled kernels, so none of that lands on the study's workers or this process."""
    if not (plots and workers > 1):
        yield None
        return
    from tpi_logs.evaluation.plots import figure_worker

    with open_executor(None, workers=min(workers, 16), setup=figure_worker) as (pool, _, _):
        pool.submit(int)  # a fork pool starts all its workers at the first call
        yield pool


class _Figures:
    """The report's figures, drawn while the fused plans are still being made.

    In ``pool`` (``_figure_pool``, warmed up already) or, without one, in this process, with
    matplotlib warmed up in a thread of this process once the study's workers run (after the
    first chunk: a fork never sees an import half done). When the rows are in (``start``, the
    study's ``rows_done``) Fig. 3 and the heatmaps are submitted: they show the
    single-template plans only, which no later (fused) cell changes; each worker (or this
    thread) refills one heatmap figure for the next (``plots.heatmap(reuse=True)``).
    ``files()`` waits for them."""

    def __init__(
        self, plots: bool, pool: Executor | None, tasks: list[TaskCase], out_dir: Path,
        summariser: Summariser,
    ) -> None:  # fmt: skip
        self.plots, self.executor, self.tasks = plots, pool, tasks
        self.out_dir, self.summariser = out_dir, summariser
        self.thread: threading.Thread | None = None
        self.pool = ExitStack()
        self.pending: list[Future[Path]] = []

    def after(self, progress: Progress | None) -> Progress:
        """``progress``, starting the matplotlib thread at its first call (one process)."""

        def told(done: int, total: int) -> None:
            if self.plots and self.executor is None and self.thread is None:
                from tpi_logs.evaluation.plots import warm_up

                self.thread = threading.Thread(target=warm_up, name="tpi_logs.plots", daemon=True)
                self.thread.start()
            if progress is not None:
                progress(done, total)

        return told

    def start(self, plans: Path | None) -> None:
        """Submit Fig. 3 of ``plans`` and the heatmaps of the rows' summary so far. Drawn in
        this process (no pool), the figures stop at the first that fails: the run fails with
        it at ``files()``, so the others would be drawn for nothing."""
        if self.thread is not None:
            self.thread.join()
        if not self.plots:
            return
        from tpi_logs.evaluation import plots as figures_of

        executor = self.executor
        if executor is None:
            executor, _, _ = self.pool.enter_context(open_executor(None, workers=1))
        summary = self.summariser.summary()
        figure3: list[Future[Path]] = []
        if plans is not None:  # first: the largest figure, so the pool's workers end together
            left = self.tasks[0].scene.calibration.left
            human = [(t.labels.experiment, t.human["left"]) for t in self.tasks
                     if t.human is not None]  # fmt: skip
            size = (left.width, left.height)
            figure3.append(
                executor.submit(figures_of.figure3_file, human, plans,
                                self.out_dir / "fig3_paths.png", image_size=size)
            )  # fmt: skip
        heatmaps: list[Future[Path]] = []
        for space, basis, m in product(("left", "3d"), BASES, METRICS):
            if any(f.done() and f.exception() for f in figure3 + heatmaps[-1:]):
                break  # one drawn here failed (a full disk): files() raises it
            heatmaps.append(
                executor.submit(figures_of.heatmap, summary, self.out_dir, m, space=space,
                                basis=basis, reuse=True)
            )  # fmt: skip
        self.pending = heatmaps + figure3

    def files(self) -> list[Path]:
        """The figures' files, once drawn (the heatmaps, then Fig. 3)."""
        return [f.result() for f in self.pending]

    def __enter__(self) -> _Figures:
        return self

    def __exit__(self, *exc: object) -> None:
        self.pool.__exit__(*exc)  # an error stops the plotting workers now
        if self.plots and self.executor is None:  # drawn in this thread: its kept heatmap goes
            from tpi_logs.evaluation.plots import forget_kept

            forget_kept()


def _write_report(
    summary: Summary,
    study: StudyResult,
    out_dir: Path,
    figures: _Figures,
    warnings: list[str],
) -> tuple[Summary, list[Path]]:
    """``summary.json``, the figures, documents and (last) the manifest of the study in
    ``out_dir`` (the matrix files are the study's: ``run_study(tables=True)``)."""
    write_summary_json(summary, out_dir)
    drawn = figures.files()
    files = [study.cells_path, *(out_dir / n for n in REPORT_FILES)]
    write_documents(summary, out_dir, figures=drawn, notes=warnings)
    files += drawn
    listed = sorted(p.name for p in out_dir.iterdir())
    (out_dir / MANIFEST).write_text(
        json.dumps({"complete": True, "files": listed}, indent=1) + "\n", encoding="utf-8"
    )
    return summary, files
