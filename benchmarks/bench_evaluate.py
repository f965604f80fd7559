"""Benchmark: the 75×75 cross-validation of the full sample set, end to end, reading the store.

    tpi-logs sample SAMPLES --subjects 15 --tasks && tpi-logs ingest SAMPLES --store STORE
    python benchmarks/bench_evaluate.py STORE OUT [--repeats N] [--workers N] [--fuse K]
                                        [--no-baseline]

Runs ``tpi_logs.evaluation.command.evaluate`` (store read, study, report, plots) ``--repeats``
times into ``OUT`` (each run replaces the previous one) and prints, per run and as the median,
the wall time, the CPU seconds used (this process and its workers) and the load average before
and after, then the headline numbers of the last run. The machine may be shared: when other
jobs hold the cores, wall time grows while CPU time grows much less, so compare CPU seconds
between versions and take wall time on a quiet machine. The README's cross-validation section
records the result on a 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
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
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--fuse", type=int, default=0)
    parser.add_argument("--no-baseline", action="store_true")
    args = parser.parse_args()
    options = StudyOptions(fuse=args.fuse, baseline=not args.no_baseline)
    walls, cpus = [], []
    for run in range(1, args.repeats + 1):
        load = os.getloadavg()[0]
        clock, cpu = time.perf_counter(), cpu_seconds()
        done = evaluate(args.store, args.out, options, workers=args.workers, force=True)
        walls.append(time.perf_counter() - clock)
        cpus.append(cpu_seconds() - cpu)
        print(
            f"run {run}: {walls[-1]:.2f} s wall, {cpus[-1]:.2f} s CPU; "
            f"load average {load:.2f} before, {os.getloadavg()[0]:.2f} after",
            flush=True,
        )
    print("\n".join([*done.warnings, *summary_lines(done.summary)]))
    print(
        f"{done.study.templates} templates x {done.study.tasks} tasks = {done.study.cells} cells "
        f"on {args.workers or os.cpu_count()} workers ({os.cpu_count()} cores): median of "
        f"{args.repeats} runs {statistics.median(walls):.2f} s wall, "
        f"{statistics.median(cpus):.2f} s CPU (runs: "
        + ", ".join(f"{w:.2f}/{c:.2f}" for w, c in zip(walls, cpus, strict=True))
        + " s wall/CPU)"
    )


if __name__ == "__main__":
    main()
