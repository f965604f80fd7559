"""Benchmark: the 75×75 cross-validation of the full sample set, end to end, reading the store.

    tpi-logs sample SAMPLES --subjects 15 --tasks && tpi-logs ingest SAMPLES --store STORE
    python benchmarks/bench_evaluate.py STORE OUT [--repeats N] [--workers N] [--fuse K]
                                        [--no-baseline] [--in-process]

Runs ``tpi-logs evaluate --store STORE --out OUT --force`` (store read, study, report, plots)
``--repeats`` times, each in a fresh process as a user runs it (interpreter start, imports and
the compiled kernels' loading included), and prints, per run and as the median, the wall time,
the CPU seconds used (the command and its workers) and the load average before and after, then
the command's summary of the last run. ``--in-process`` calls
``tpi_logs.evaluation.command.evaluate`` in this process instead (its second and later runs pay
no imports and no kernel loading). The machine may be shared: when other
jobs hold the cores, wall time grows while CPU time grows much less, so compare CPU seconds
between versions and take wall time on a quiet machine. The README's cross-validation section
records the result on a 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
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


def command(args: argparse.Namespace) -> list[str]:
    """The ``tpi-logs evaluate`` command line of the benchmark's options (``-P``: the package
    from ``PYTHONPATH`` or the environment, never from the current folder)."""
    line = [sys.executable, "-P", "-m", "tpi_logs", "evaluate", "--store", str(args.store),
            "--out", str(args.out), "--force", "--fuse", str(max(args.fuse, 1))]  # fmt: skip
    if args.workers:
        line += ["--workers", str(args.workers)]
    return line + (["--no-baseline"] if args.no_baseline else [])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--fuse", type=int, default=0)
    parser.add_argument("--no-baseline", action="store_true")
    parser.add_argument("--in-process", action="store_true")
    args = parser.parse_args()
    options = StudyOptions(fuse=args.fuse, baseline=not args.no_baseline)
    walls, cpus = [], []
    for run in range(1, args.repeats + 1):
        load = os.getloadavg()[0]
        clock, cpu = time.perf_counter(), cpu_seconds()
        if args.in_process:
            done = evaluate(args.store, args.out, options, workers=args.workers, force=True)
        else:
            ran = subprocess.run(command(args), capture_output=True, text=True, check=False)
            if ran.returncode:
                sys.exit(f"bench_evaluate: the command failed: {ran.stderr.strip()}")
        walls.append(time.perf_counter() - clock)
        cpus.append(cpu_seconds() - cpu)
        print(
            f"run {run}: {walls[-1]:.2f} s wall, {cpus[-1]:.2f} s CPU; "
            f"load average {load:.2f} before, {os.getloadavg()[0]:.2f} after",
            flush=True,
        )
    if args.in_process:
        print("\n".join([*done.warnings, *summary_lines(done.summary)]))
        study = done.study
        cells = f"{study.templates} templates x {study.tasks} tasks = {study.cells} cells"
        how = "evaluate() in this process"
    else:
        print(ran.stdout.rstrip())
        cells = "tpi-logs evaluate" + (f" --fuse {args.fuse}" if args.fuse > 1 else "")
        how = "fresh processes"
    print(
        f"{cells} on {args.workers or os.cpu_count()} workers ({os.cpu_count()} cores, {how}): "
        f"median of {args.repeats} runs {statistics.median(walls):.2f} s wall, "
        f"{statistics.median(cpus):.2f} s CPU (runs: "
        + ", ".join(f"{w:.2f}/{c:.2f}" for w, c in zip(walls, cpus, strict=True))
        + " s wall/CPU)"
    )


if __name__ == "__main__":
    main()
