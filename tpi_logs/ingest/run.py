"""Ingest many logs into the template store: each file on its own, failures reported, not fatal.

Several logs are read at once, one per worker process (``jobs``, all cores by default). Workers
only compute templates; the calling process is the store's one writer and adds them in the order
of the logs, so the store ends the same however the work was spread. A worker that dies (a
decoder crashing on a damaged file) costs only its own log: the logs it may have been reading are
read again one by one, each in a fresh process, and the one that kills its process fails.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tpi_logs.atomic import check_outside
from tpi_logs.errors import InvalidArgumentError, LogError, StoreError, TpiError
from tpi_logs.ingest.build import NOT_A_DEMONSTRATION, log_kind, read_log, template_of
from tpi_logs.ingest.calibration import load_calibration
from tpi_logs.ingest.config import IngestConfig
from tpi_logs.ingest.notes import Note
from tpi_logs.ingest.paths import find_logs
from tpi_logs.lifetime import pool_worker
from tpi_logs.store import TemplateStore
from tpi_logs.template import Labels, Template

if TYPE_CHECKING:
    from concurrent.futures import Future, ProcessPoolExecutor

INGESTED, PRESENT, SKIPPED, FAILED = "ingested", "already present", "skipped", "failed"


@dataclass
class Outcome:
    """What happened to one log."""

    path: Path
    status: str  # INGESTED, PRESENT, SKIPPED (a task scene) or FAILED
    id: str = ""
    reason: str = ""  # why it was skipped or failed
    labels: Labels | None = None
    steps: int = 0
    warnings: list[Note] = field(default_factory=list)


def failure_reason(exc: Exception) -> str:
    """What a FAILED outcome says about ``exc`` (``info`` predicts with the same words)."""
    if isinstance(exc, LogError):
        return exc.problem
    if isinstance(exc, TpiError):
        return str(exc)
    return f"cannot be read ({type(exc).__name__}: {' '.join(str(exc).split())})"  # one line


def _read(
    path: Path,
    config: IngestConfig | None,
    progress: Callable[[int, int], None] | None = None,
    compiled: bool | None = None,
) -> Outcome | tuple[Template, list[Note]]:
    """A log's template and warnings, or the SKIPPED / FAILED outcome (no store involved).

    ``compiled``: markers by the compiled kernel (True), its numpy twin (False, the same
    positions), or by the log's length (None: ``vision.markers.kernel_pays``)."""
    try:
        kind, labels = log_kind(path, config)
        if kind == "task":
            return Outcome(path, SKIPPED, reason=NOT_A_DEMONSTRATION, labels=labels)
        return template_of(read_log(path, config, progress=progress, compiled=compiled))
    except Exception as exc:  # a damaged file can break a decoder in ways nobody planned for
        return Outcome(path, FAILED, reason=failure_reason(exc))


def _add(path: Path, store: TemplateStore, read: Outcome | tuple[Template, list[Note]]) -> Outcome:
    if isinstance(read, Outcome):
        return read
    template, warnings = read
    try:
        added = store.add(template)
    except StoreError:  # the store's problem (a full disk), not this log's: stop the run
        raise
    except Exception as exc:
        return Outcome(path, FAILED, reason=failure_reason(exc))
    status = INGESTED if added.created else PRESENT
    return Outcome(path, status, added.id, "", template.labels, len(template.stamps), warnings)


def ingest_log(
    path: Path,
    store: TemplateStore,
    config: IngestConfig | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> Outcome:
    """Read one demonstration and add its template.

    A task scene is SKIPPED before its frames are read (it is no demonstration, but belongs
    beside them); a file that cannot be used is FAILED. A store that cannot be written (a full
    disk) raises ``StoreError``: that is no fault of the log.
    """
    return _add(path, store, _read(path, config, progress))


def default_jobs() -> int:
    """Worker processes for ``ingest_paths``: the cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def ingest_paths(
    paths: Iterable[Path | str],
    store_path: Path,
    config: IngestConfig | None = None,
    *,
    jobs: int | None = None,
    on_start: Callable[[Path, int, int], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[Outcome]:
    """Ingest every log under ``paths`` into the store at ``store_path``, in order.

    ``jobs`` logs are read at once in worker processes (``default_jobs()`` when None; 1 reads
    them one after the other in this process). ``on_start(path, index, count)`` before each file
    (in parallel: as its template is added), ``progress(done, total)`` within one (only when
    logs are read in this process).
    A store that cannot be written stops the run with one ``StoreError`` saying how far
    it got (what was committed before stays).
    """
    paths = list(paths)
    logs = find_logs(paths)
    if not logs:
        named = ", ".join(map(str, paths)) or "paths"
        hold = "holds" if len(paths) == 1 else "hold"
        raise LogError(named, f"{hold} no logs (.mcap, .bag or ROS 2 bag folders)")
    if jobs is not None and jobs < 1:
        raise InvalidArgumentError(f"jobs must be at least 1, got {jobs}", argument="jobs")
    check_outside(store_path, logs, what="the log", flag="--store")  # inputs stay as they are
    if config is not None and config.overrides.calibration:  # one refusal for every log, no store
        load_calibration(config.overrides.calibration)
    jobs = min(jobs or default_jobs(), len(logs))
    # a process that reads several logs repays the marker kernel's loading; one log, by its length
    compiled = True if len(logs) > jobs else None
    outcomes: list[Outcome] = []
    reads = _in_workers(logs, config, jobs, compiled) if jobs > 1 else None
    if reads is not None:
        next(reads)  # the workers are forked before the store is opened
    with TemplateStore(store_path) as store:
        for index, path in enumerate(logs):
            if on_start is not None:
                on_start(path, index, len(logs))
            read = next(reads) if reads is not None else _read(path, config, progress, compiled)
            try:
                outcomes.append(_add(path, store, read))
            except StoreError as exc:
                made = sum(o.status == INGESTED for o in outcomes)
                raise StoreError(
                    exc.path,
                    f"{exc.problem}; stopped at {path} ({made} template(s) stored before it, "
                    f"{len(logs) - index - 1} log(s) not tried)",
                ) from None
    return outcomes


def _pool(workers: int) -> ProcessPoolExecutor:
    # fork: workers start with the readers already imported and need no ``__main__`` guard in
    # the caller's script; they are forked before the store is opened and touch nothing but
    # the log they read (OpenCV's thread pool survives the fork; cv2.setNumThreads in the
    # child would hang); multiprocessing is imported here, by the commands that start workers
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    context = multiprocessing.get_context("fork")
    return ProcessPoolExecutor(workers, mp_context=context, initializer=pool_worker)


def _in_workers(
    logs: list[Path], config: IngestConfig | None, jobs: int, compiled: bool | None
) -> Iterator[Outcome | tuple[Template, list[Note]]]:
    """``_read`` of each log in worker processes, yielded in the order of ``logs``; the workers
    are started on the first ``next``."""
    from concurrent.futures.process import BrokenProcessPool

    with _pool(jobs) as pool:
        futures: list[Future[Any]] = [
            pool.submit(_read, path, config, None, compiled) for path in logs
        ]
        yield None  # type: ignore[misc]  # started
        for path, future in zip(logs, futures, strict=True):
            try:
                yield future.result()
            except BrokenProcessPool:
                yield _alone(path, config, compiled)


def _alone(
    path: Path, config: IngestConfig | None, compiled: bool | None
) -> Outcome | tuple[Template, list[Note]]:
    """``_read`` of one log in a process of its own: if the process dies, the log is to blame."""
    from concurrent.futures.process import BrokenProcessPool

    with _pool(1) as pool:
        try:
            return pool.submit(_read, path, config, None, compiled).result()
        except BrokenProcessPool:
            return Outcome(path, FAILED, reason="cannot be read (the reading process crashed)")
