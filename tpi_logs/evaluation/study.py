"""The paper's N×N cross-validation (VI): every stored template planned into every task scene.

For template i and task j the hand path of i is imitated in each camera, the two image plans are
triangulated, and each is compared with the human path recorded in scene j: APD, MSD and R²
resampled over time and over arc length (``rows``, ``cells``). Rows are computed in chunks by the
runner's executor (in this process, a process pool or a Dask cluster) and each chunk's cells are
written to its own part file as it arrives (``parts``). Optional extra rows per task: fused plans
(``fuse`` best templates other than the task's own demonstration) and a DMP baseline
(``baseline``).
"""

from __future__ import annotations

import heapq
import math
import os
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tpi_logs import compiled
from tpi_logs.atomic import new_temp
from tpi_logs.errors import InvalidArgumentError
from tpi_logs.evaluation.cases import StudyOptions, TaskCase
from tpi_logs.evaluation.cells import Cell
from tpi_logs.evaluation.parts import join, join_plans, write_part, write_plans
from tpi_logs.evaluation.report import join_tables
from tpi_logs.evaluation.rows import Chunk, run_fused, run_rows
from tpi_logs.evaluation.runner import open_executor, run_jobs
from tpi_logs.template import Template


@dataclass
class StudyResult:
    """Where a study's cells went and how many there are."""

    cells_path: Path
    plans_path: Path | None
    templates: int
    tasks: int
    cells: int
    chunks: int
    tables: bool = False  # cells.csv and cells.json written beside cells.jsonl


Progress = Callable[[int, int], None]
"""Called with (template rows or fused tasks done, total) as chunks arrive."""
CellsSink = Callable[[list[Cell]], None]
"""Called with each chunk's cells in the order of ``cells.jsonl`` (rows, then fused plans)."""
RowsDone = Callable[[Path | None], None]
"""Called once every template row is in (before the fused plans), with ``plans.npz``."""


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
    tables: bool = False,
    cells: CellsSink | None = None,
    rows_done: RowsDone | None = None,
) -> StudyResult:
    """Run the study and write ``work_dir/cells.jsonl`` (and ``plans.npz``), chunk order.

    ``tables``: also ``cells.csv`` and ``cells.json`` (``report.write_tables``'s bytes, each
    chunk's rows formatted by its worker). ``cells`` is handed every chunk's cells in file
    order (e.g. ``report.Summariser.add_all``), so nothing needs to read the file back.
    ``rows_done`` is called when the rows are in and ``plans.npz`` written, while the fused
    plans are still to come (the report's figures of the rows can be drawn meanwhile).

    The part files go to a scratch folder of this run's own (``.parts.tpi-tmp-<pid>-…``),
    removed at the end; a killed run's is removed by the next write into ``work_dir``.

    ``load`` fetches a template by id (the store's ``get``), so only the templates of the chunks
    in flight are in memory. ``workers`` defaults to the machine's cores; ``scheduler`` is a Dask
    scheduler address or ``"local"`` (a ``LocalCluster``). Deterministic whatever the schedule.
    """
    options = options or StudyOptions()
    options.check()
    if not template_ids:
        raise InvalidArgumentError("template_ids is empty: the study needs at least one template")
    if not tasks:
        raise InvalidArgumentError("tasks is empty: the study needs at least one task scene")
    workers = workers or os.cpu_count() or 1
    # small chunks: a worker that finishes early takes the next, so none idles for long at the end
    size = chunk_rows or max(1, math.ceil(len(template_ids) / (32 * workers)))
    work_dir.mkdir(parents=True, exist_ok=True)
    parts = new_temp(work_dir / "parts", folder=True)  # its own scratch, never a user's folder
    try:
        return _study(template_ids, load, tasks, work_dir, parts, options, workers, scheduler,
                      size, progress, tables, cells, rows_done)  # fmt: skip
    finally:
        shutil.rmtree(parts, ignore_errors=True)


def _study(
    template_ids: Sequence[str],
    load: Callable[[str], Template],
    tasks: list[TaskCase],
    work_dir: Path,
    parts: Path,
    options: StudyOptions,
    workers: int,
    scheduler: str | None,
    size: int,
    progress: Progress | None,
    tables: bool,
    sink: CellsSink | None,
    rows_done: RowsDone | None,
) -> StudyResult:
    row_jobs = [[load(i) for i in ids] for ids in chunked(list(template_ids), size)]
    done, total = 0, len(template_ids) + (len(tasks) if options.fuse > 1 else 0)
    if workers > 1 and not scheduler:
        compiled.ready(wait=True)  # forked workers inherit every compiled kernel, none loads them
    scored: list[tuple[str, str, float]] = []  # (task, template, score) of the usable tpi cells
    rows, fused = _InOrder(sink), _InOrder(sink)
    with open_executor(tasks, workers=workers, scheduler=scheduler) as (executor, shared, ahead):
        for chunk in run_jobs(executor, run_rows, row_jobs, shared, options, tables,
                              in_flight=ahead):  # fmt: skip
            _write_chunk(parts / f"rows-{chunk.index:06d}", chunk)
            write_plans(parts / f"plans-{chunk.index:06d}.npz", chunk.plans)
            scored += [
                (c["task"], c["template"], c["score"])
                for c in chunk.cells
                if c["method"] == "tpi" and c["score"] is not None
            ]
            rows.add(chunk.index, chunk.cells)
            done += len(row_jobs[chunk.index])
            if progress:
                progress(done, total)
        del row_jobs
        plans_path = join_plans(sorted(parts.glob("plans-*.npz")), work_dir / "plans.npz")
        if rows_done is not None:
            rows_done(plans_path)
        if options.fuse > 1:
            order = {name: n for n, name in enumerate(template_ids)}
            fuse_jobs = chunked(_fusion_jobs(scored, tasks, options.fuse, order, load), size)
            for chunk in run_jobs(executor, run_fused, fuse_jobs, shared, options, tables,
                                  in_flight=ahead):  # fmt: skip
                _write_chunk(parts / f"fused-{chunk.index:06d}", chunk)
                fused.add(chunk.index, chunk.cells)
                done += len(fuse_jobs[chunk.index])
                if progress:
                    progress(done, total)
    names = sorted(p.stem for p in parts.glob("rows-*.jsonl"))
    names += sorted(p.stem for p in parts.glob("fused-*.jsonl"))
    cells_path = work_dir / "cells.jsonl"
    count = join([parts / f"{n}.jsonl" for n in names], cells_path)
    if tables:
        join_tables((_tables_of(parts / n) for n in names), work_dir)
    return StudyResult(
        cells_path,
        plans_path,
        len(template_ids),
        len(tasks),
        count,
        math.ceil(len(template_ids) / size),
        tables,
    )


class _InOrder:
    """Hands chunks' cells to a sink in chunk order, whatever order they arrive in (a chunk
    waits here only until the ones before it have come)."""

    def __init__(self, sink: CellsSink | None) -> None:
        self.sink, self.next, self.waiting = sink, 0, {}

    def add(self, index: int, cells: list[Cell]) -> None:
        if self.sink is None:
            return
        self.waiting[index] = cells
        while self.next in self.waiting:
            self.sink(self.waiting.pop(self.next))
            self.next += 1


def _write_chunk(stem: Path, chunk: Chunk) -> None:
    """A chunk's part files: ``.jsonl`` (its worker's lines when it formatted them), and its
    ``.csv`` and ``.json`` texts when it did."""
    text = chunk.text
    write_part(stem.with_suffix(".jsonl"), chunk.cells, text.jsonl if text else None)
    if text is not None:
        for suffix, part in ((".csv", text.csv), (".json", text.json)):
            with open(stem.with_suffix(suffix), "x", encoding="utf-8", newline="") as f:
                f.write(part)


def _tables_of(stem: Path) -> tuple[str, str]:
    """A chunk's ``cells.csv`` rows and ``cells.json`` objects back from its part files."""
    texts = []
    for suffix in (".csv", ".json"):
        with open(stem.with_suffix(suffix), encoding="utf-8", newline="") as f:
            texts.append(f.read())
    return texts[0], texts[1]


def _fusion_jobs(
    scored: list[tuple[str, str, float]],
    tasks: list[TaskCase],
    k: int,
    order: dict[str, int],
    load: Callable[[str], Template],
) -> list[tuple[int, list[Template]]]:
    """Per task: the ``k`` best-scored usable templates other than its own demonstration, from
    the (task, template, score) of the rows' usable cells.

    Ties go to the template listed first, so the choice is deterministic (whatever the order
    the rows arrived in)."""
    index = {t.name: j for j, t in enumerate(tasks)}
    best: dict[int, list[tuple[float, int]]] = {j: [] for j in range(len(tasks))}
    for task, template, score in scored:
        j = index[task]
        if template == tasks[j].own:
            continue
        heap = best[j]
        item = (score, -order[template])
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
