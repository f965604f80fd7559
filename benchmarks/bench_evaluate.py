"""Benchmark: the 75×75 cross-validation of the full sample set, end to end, reading the store.

    tpi-logs sample SAMPLES --subjects 15 && tpi-logs ingest SAMPLES --store STORE
    python benchmarks/bench_evaluate.py STORE OUT [--workers N] [--fuse K] [--no-baseline]

Prints the wall time of ``tpi_logs.evaluation.crossval.evaluate`` (store read, study, report,
plots) and the headline numbers; the README records the result on a 2-core machine.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from tpi_logs.evaluation.crossval import StudyOptions, evaluate
from tpi_logs.evaluation.report import summary_lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--fuse", type=int, default=0)
    parser.add_argument("--no-baseline", action="store_true")
    args = parser.parse_args()
    clock = time.perf_counter()
    done = evaluate(
        args.store,
        args.out,
        StudyOptions(fuse=args.fuse, baseline=not args.no_baseline),
        workers=args.workers,
    )
    seconds = time.perf_counter() - clock
    print("\n".join([*done.warnings, *summary_lines(done.summary)]))
    print(
        f"{done.study.templates} templates x {done.study.tasks} tasks = {done.study.cells} cells "
        f"in {seconds:.1f} s wall (evaluate reported {done.seconds:.1f} s)"
    )


if __name__ == "__main__":
    main()
