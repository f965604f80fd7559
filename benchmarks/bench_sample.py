"""Benchmark: time to generate the full sample set (5 experiments x 15 subjects) and its size.

Run: ``python benchmarks/bench_sample.py [OUT_DIR] [--format mcap]``; prints one line per
measurement. The figure recorded in ``sample_logs/README.md`` comes from this script.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from tpi_logs.sample.record import sample_jobs, summary, write_sample_set
from tpi_logs.sample.world import EXPERIMENTS, SUBJECTS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", nargs="?", type=Path, help="keep the logs here (default: temp)")
    parser.add_argument("--format", default="mcap")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    out = args.out_dir or Path(tempfile.mkdtemp(prefix="bench-sample-"))
    try:
        jobs = sample_jobs(EXPERIMENTS, SUBJECTS, args.format, seed=0, tasks=False)
        start = time.perf_counter()
        written = write_sample_set(out, jobs, workers=args.workers)
        seconds = time.perf_counter() - start
        print(f"{args.format}: " + summary(written, seconds))
        print(f"per demonstration: {seconds / len(written):.2f} s wall")
    finally:
        if args.out_dir is None:
            shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
