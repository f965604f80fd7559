"""Terminal output of ``ingest`` and ``info``: progress bars, the summary table, the topic table."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console
from rich.table import Table

from tpi_logs.ingest.config import IngestConfig
from tpi_logs.ingest.info import LogInfo
from tpi_logs.ingest.notes import summary
from tpi_logs.ingest.pairing import PERIOD_FRACTION
from tpi_logs.ingest.planned import PlanFacts, plan_lines
from tpi_logs.ingest.run import FAILED, INGESTED, PRESENT, SKIPPED, Outcome, ingest_paths


def ingest_with_progress(
    paths: Sequence[Path],
    store: Path,
    config: IngestConfig,
    console: Console,
    *,
    jobs: int | None = None,
) -> list[Outcome]:
    """Ingest with a bar for all files and one for the current file (hidden when not a tty)."""
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

    from tpi_logs.progress import transient_bar  # here: ``info`` draws no bar

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with transient_bar(console, *columns) as bars:
        overall = bars.add_task("logs", total=None)
        current = bars.add_task("", total=None)

        def on_start(path: Path, index: int, count: int) -> None:
            bars.update(overall, total=count, completed=index)
            bars.update(current, description=path.name, completed=0, total=None)

        def progress(done: int, total: int) -> None:
            bars.update(current, completed=done, total=total)

        outcomes = ingest_paths(
            paths, store, config, jobs=jobs, on_start=on_start, progress=progress
        )
        bars.update(overall, completed=len(outcomes))
    return outcomes


def _line(console: Console, text: str) -> None:
    console.print(text, markup=False, highlight=False, soft_wrap=True)


def print_outcomes(outcomes: Sequence[Outcome], console: Console, *, verbose: bool = False) -> None:
    """The summary table and counts, then warnings, skipped and failed files.

    Each file's warnings are one line of counts (every warning with ``verbose``); skipped files
    are one line per reason (one per file with ``verbose``); every failure is shown in full.
    """
    table = Table(title="ingest")
    for column in ("log", "result", "id", "exp", "subj", "trial", "steps"):
        table.add_column(column, overflow="fold")
    for o in outcomes:
        labels = (o.labels.experiment, o.labels.subject, o.labels.trial) if o.labels else ("",) * 3
        steps = str(o.steps) if o.steps else ""
        table.add_row(str(o.path), o.status, o.id, *map(str, labels), steps)
    console.print(table)
    counts = Counter(o.status for o in outcomes)
    order = (INGESTED, PRESENT, SKIPPED, FAILED)  # not the order the workers finished in
    console.print(", ".join(f"{counts[s]} {s}" for s in order if counts[s]))
    for o in outcomes:
        if verbose:
            for warning in o.warnings:
                _line(console, f"warning: {o.path}: {warning}")
        elif o.warnings:
            _line(console, f"warning: {o.path}: {summary(o.warnings)} (-v for details)")
    skipped = [o for o in outcomes if o.status == SKIPPED]
    if verbose:
        for o in skipped:
            _line(console, f"skipped: {o.path}: {o.reason}")
    else:
        for reason, n in Counter(o.reason for o in skipped).items():
            _line(console, f"skipped: {n} log{'s' if n > 1 else ''}: {reason}")
    for o in outcomes:
        if o.status == FAILED:
            _line(console, f"failed: {o.path}: {o.reason}")


def outcomes_json(outcomes: Sequence[Outcome]) -> list[dict[str, object]]:
    """``ingest --json``: one object per log (path, result, id, labels, steps, warnings)."""
    return [
        {
            "log": str(o.path),
            "result": o.status,
            "id": o.id or None,
            "reason": o.reason,
            "experiment": o.labels.experiment if o.labels else None,
            "subject": o.labels.subject if o.labels else None,
            "trial": o.labels.trial if o.labels else None,
            "steps": o.steps or None,
            "warnings": [str(w) for w in o.warnings],
        }
        for o in outcomes
    ]


def info_json(info: LogInfo, plans: Sequence[PlanFacts] = ()) -> dict[str, object]:
    """``info --json``: the log, its topics and uses, ingest's prediction, the plans it holds."""
    check = info.prediction
    return {
        "log": str(info.path),
        "format": info.format,
        "start_ns": info.start_ns,
        "end_ns": info.end_ns,
        "duration_s": round(max(info.end_ns - info.start_ns, 0) * 1e-9, 6),
        "topics": [
            {
                "topic": r.topic.name,
                "type": r.topic.msgtype,
                "messages": r.topic.count,
                "use": r.use,
            }
            for r in info.topics
        ],
        "marker_source": info.streams.marker_source if info.streams is not None else None,
        "side_by_side": info.streams.side_by_side if info.streams is not None else None,
        "ingest": {
            "status": FAILED if info.problem else (check.status if check else None),
            "reason": info.problem or (check.reason if check else ""),
            "pairs_read": check.pairs if check else 0,
            "warnings": [str(n) for n in check.notes] if check else [],
        },
        "plans": [p.to_json() for p in plans],
    }


def print_info(info: LogInfo, console: Console, plans: Sequence[PlanFacts] = ()) -> None:
    """The topics of a log with counts and uses, what ingest will read, any problem, and the
    plans a planned log holds (``planned.planned_summary``)."""
    seconds = max(info.end_ns - info.start_ns, 0) * 1e-9
    console.print(f"{info.path}: {info.format} log, {seconds:.2f} s", markup=False)
    table = Table()
    for column in ("topic", "type", "messages", "tpi-logs uses it for"):
        table.add_column(column, overflow="fold")
    for row in info.topics:
        table.add_row(row.topic.name, row.topic.msgtype, str(row.topic.count), row.use)
    console.print(table)
    if info.streams is not None:
        console.print(f"markers from: {info.streams.marker_source}", markup=False)
        if info.streams.side_by_side:
            _line(
                console,
                f"stereo frames: each {info.streams.side_by_side} frame is split in halves "
                "(left half: left camera, right half: right camera)",
            )
    check = info.prediction
    if check is not None and check.pairs:
        period = ""
        if check.period_ns:
            period = f" ({PERIOD_FRACTION:g} x the {check.period_ns / 1e6:g} ms frame period)"
        clock = "header stamps" if check.clock == "header" else "log time"
        console.print(
            f"first {check.pairs} stereo pairs read: paired by {clock} within "
            f"{check.tolerance_ns / 1e6:g} ms{period}",
            markup=False,
        )
        for note in check.notes:
            _line(console, f"warning: {note}")
    if info.problem:
        _line(console, f"ingest would fail: {info.problem}")
    elif check is not None and check.status == SKIPPED:
        _line(console, f"ingest will skip it: {check.reason} (plan can read it)")
    elif check is not None:
        _line(console, "ingest will succeed (from its first frames)")
    if plans:
        _line(console, f"planned by tpi-logs: {len(plans)} plan{'s' if len(plans) > 1 else ''}")
        for line in plan_lines(list(plans)):
            _line(console, line)
