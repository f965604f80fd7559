"""Terminal side of ``tpi-logs sample``: a progress bar while the set is written, a summary."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console

from tpi_logs.progress import transient_bar
from tpi_logs.sample.record import Job, summary, write_sample_set


def write_with_progress(out_dir: Path, jobs: Sequence[Job]) -> str:
    """Write ``jobs`` into ``out_dir`` under a transient bar; what was written, in one line."""
    start = time.perf_counter()
    console = Console(stderr=True)  # off a terminal, a bar's closing newline precedes errors
    with transient_bar(console) as bar:
        task = bar.add_task("sample logs", total=len(jobs))
        written = write_sample_set(out_dir, jobs, progress=lambda _: bar.advance(task))
    return summary(written, time.perf_counter() - start) + f" into {out_dir}"
