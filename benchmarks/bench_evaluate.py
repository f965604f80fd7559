"""Benchmark: the 75×75 cross-validation of the full sample set, end to end, reading the store.

    tpi-logs sample SAMPLES --subjects 15 && tpi-logs ingest SAMPLES --store STORE
    python benchmarks/bench_evaluate.py STORE OUT [--workers N] [--fuse K] [--no-baseline]

Prints the wall time of ``tpi_logs.evaluation.command.evaluate`` (store read, study, report,
plots), the CPU seconds it used (this process and its workers) and the load average around the
run, and the headline numbers. The machine is shared: when other jobs hold the cores, wall time
grows while CPU time stays, so compare CPU seconds between versions and wall time on a quiet
machine. The README's cross-validation section records the results on a 2-core machine
(75×75 sample store: 37.2 s wall / 66.4 s CPU before the batched metrics, 16.8 s / 28.7 s after).
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from pathlib import Path

from tpi_logs.evaluation.cases import StudyOptions
from tpi_logs.evaluation.command import evaluate
from tpi_logs.evaluation.report import summary_lines


def cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children (the workers)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    workers = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + workers.ru_utime + workers.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--fuse", type=int, default=0)
    parser.add_argument("--no-baseline", action="store_true")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    clock, cpu = time.perf_counter(), cpu_seconds()
    done = evaluate(
        args.store,
        args.out,
        StudyOptions(fuse=args.fuse, baseline=not args.no_baseline),
        workers=args.workers,
    )
    seconds, cpu = time.perf_counter() - clock, cpu_seconds() - cpu
    print("\n".join([*done.warnings, *summary_lines(done.summary)]))
    print(
        f"{done.study.templates} templates x {done.study.tasks} tasks = {done.study.cells} cells "
        f"in {seconds:.1f} s wall (evaluate reported {done.seconds:.1f} s), {cpu:.1f} s CPU on "
        f"{os.cpu_count()} cores; load average {load:.1f} before, {os.getloadavg()[0]:.1f} after"
    )


if __name__ == "__main__":
    main()
