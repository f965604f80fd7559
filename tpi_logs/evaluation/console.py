"""Terminal side of ``tpi-logs evaluate``: a progress bar over the cells, then the summary lines."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rich.console import Console

from tpi_logs.evaluation.cases import StudyOptions
from tpi_logs.evaluation.command import evaluate
from tpi_logs.evaluation.report import summary_lines
from tpi_logs.progress import transient_bar


def evaluate_with_progress(
    store: Path,
    out: Path,
    options: StudyOptions,
    *,
    task_paths: Sequence[Path] = (),
    workers: int | None = None,
    scheduler: str | None = None,
    plots: bool = True,
    force: bool = False,
) -> list[str]:
    """Run the study under a transient bar on stderr (none where stderr is no terminal: the
    bar's closing newline would precede a one-line error); warnings, the summary and what was
    written."""
    console = Console(stderr=True)
    with transient_bar(console) as bar:
        task = bar.add_task("cross-validation", total=None)
        done = evaluate(
            store,
            out,
            options,
            task_paths=task_paths,
            workers=workers,
            scheduler=scheduler,
            plots=plots,
            force=force,
            progress=lambda n, total: bar.update(task, completed=n, total=total),
            phase=lambda words: bar.update(task, description=words, completed=0, total=None),
        )
    return [
        *(f"warning: {line}" for line in done.warnings),
        *summary_lines(done.summary),
        f"{done.study.templates} templates x {done.study.tasks} tasks, {done.study.cells} cells "
        f"in {done.seconds:.1f} s; wrote {len(done.files)} files into {out}",
    ]
