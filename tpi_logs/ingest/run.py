"""Ingest many logs into the template store: each file on its own, failures reported, not fatal."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from tpi_logs.errors import LogError, TpiError
from tpi_logs.ingest.build import NOT_A_DEMONSTRATION, log_kind, read_log, template_of
from tpi_logs.ingest.config import IngestConfig
from tpi_logs.ingest.notes import Note
from tpi_logs.ingest.paths import find_logs
from tpi_logs.store import TemplateStore
from tpi_logs.template import Labels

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
    return f"cannot be read ({type(exc).__name__}: {exc})"


def ingest_log(
    path: Path,
    store: TemplateStore,
    config: IngestConfig | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> Outcome:
    """Read one demonstration and add its template.

    A task scene is SKIPPED before its frames are read (it is no demonstration, but belongs
    beside them); a file that cannot be used is FAILED.
    """
    try:
        kind, labels = log_kind(path, config)
        if kind == "task":
            return Outcome(path, SKIPPED, reason=NOT_A_DEMONSTRATION, labels=labels)
        template, warnings = template_of(read_log(path, config, progress=progress))
        added = store.add(template)
    except Exception as exc:  # a damaged file can break a decoder in ways nobody planned for
        return Outcome(path, FAILED, reason=failure_reason(exc))
    status = INGESTED if added.created else PRESENT
    return Outcome(path, status, added.id, "", template.labels, len(template.stamps), warnings)


def ingest_paths(
    paths: Iterable[Path | str],
    store_path: Path,
    config: IngestConfig | None = None,
    *,
    on_start: Callable[[Path, int, int], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[Outcome]:
    """Ingest every log under ``paths`` into the store at ``store_path``, in order.

    ``on_start(path, index, count)`` before each file, ``progress(done, total)`` within one.
    """
    logs = find_logs(paths)
    if not logs:
        raise TpiError("no logs found (.mcap, .bag or ROS 2 bag folders)")
    outcomes: list[Outcome] = []
    with TemplateStore(store_path) as store:
        for index, path in enumerate(logs):
            if on_start is not None:
                on_start(path, index, len(logs))
            outcomes.append(ingest_log(path, store, config, progress=progress))
    return outcomes
