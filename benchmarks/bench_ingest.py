"""Ingest throughput (stereo pairs/s) beside bare read-and-decode of the same log, and peak memory.

    python benchmarks/bench_ingest.py [--repeat 8] [--jpeg] [--log PATH] [--rounds 3]
    python benchmarks/bench_ingest.py --several [FOLDER]   # logs at once: 1 worker vs 1 per core

Without ``--log`` it writes a long MCAP: the sample demonstration (experiment 1, subject 1)
played ``--repeat`` times back to back (stamps shifted). ``--rounds`` times, bare and ingest are
measured one after the other (medians printed: the load of a shared machine drifts between
runs), each in a fresh process so its peak resident memory (ru_maxrss) is its own, its CPU
seconds beside its wall time. "bare" = LogReader streaming of the
camera topics, CDR decoding and image decoding to RGB; "ingest" = the whole ``ingest`` of that
log into a new SQLite store; both are timed after their imports (and ingest after loading its
compiled marker kernel, a one-off ~0.5 s), so the ratio is one of throughput. ``--several``
ingests every demonstration of a folder (the committed sample logs by default) once with
``jobs=1`` and once with one worker per core.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from tpi_logs.sample.record import write_log
from tpi_logs.sample.world import FRAME_NS, make_demonstration

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"


def long_demo(repeat: int):
    """The demonstration ``repeat`` times in a row: one long log of real frames."""
    demo = make_demonstration(1, 1)
    n = demo.frames
    stamps = demo.stamps[0] + FRAME_NS * np.arange(n * repeat, dtype=np.int64)
    offsets = demo.stamps_right - demo.stamps
    return replace(
        demo,
        stamps=stamps,
        stamps_right=stamps + np.tile(offsets, repeat),
        markers=np.tile(demo.markers, (repeat, 1, 1)),
    )


def bare(path: Path) -> dict[str, float]:
    from tpi_logs.ingest.discover import discover
    from tpi_logs.logs.decode import image_rgb
    from tpi_logs.logs.read import LogReader

    start, cpu = time.perf_counter(), time.process_time()
    frames = 0
    with LogReader(path) as reader:
        streams = discover(path, reader.topics)
        images = [c.image for c in streams.cameras.values()]
        for message in reader.messages(images):
            image_rgb(reader.decode(message), message.topic)
            frames += 1
    return {
        "seconds": time.perf_counter() - start,
        "cpu": time.process_time() - cpu,
        "pairs": frames / 2,
    }


def ingest(path: Path, jobs: int | None = None) -> dict[str, float]:
    from tpi_logs.ingest.run import FAILED, ingest_paths
    from tpi_logs.vision.markers import detect_markers

    detect_markers(np.zeros((8, 8, 3), np.uint8))  # numba's compiled code loaded, as imports are

    with tempfile.TemporaryDirectory() as folder:
        start, cpu = time.perf_counter(), time.process_time()
        outcomes = ingest_paths([path], Path(folder) / "store.sqlite", jobs=jobs)
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    failed = [o for o in outcomes if o.status == FAILED]  # a log in two formats: present
    if failed:
        raise SystemExit(f"ingest failed: {failed[0].path}: {failed[0].reason}")
    pairs = sum(o.steps for o in outcomes)
    return {"seconds": seconds, "cpu": cpu, "pairs": pairs, "logs": len(outcomes)}


def child(mode: str, path: Path) -> None:
    result = bare(path) if mode == "bare" else ingest(path, 1 if mode == "ingest1" else None)
    result["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(result))


def several(folder: Path) -> None:
    one, all_cores = measure("ingest1", folder), measure("ingest", folder)
    print(f"{one['logs']:.0f} logs in {folder}, {one['pairs']:.0f} stereo pairs")
    print(f"one at a time:      {one['seconds']:6.1f} s   peak {one['peak_mb']:.0f} MB")
    print(f"one worker per core: {all_cores['seconds']:6.1f} s   (parent's peak "
          f"{all_cores['peak_mb']:.0f} MB)")  # fmt: skip
    print(f"speed-up: {one['seconds'] / all_cores['seconds']:.2f}  "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")  # fmt: skip


def measure(mode: str, path: Path) -> dict[str, float]:
    out = subprocess.run(
        [sys.executable, __file__, "--child", mode, "--log", str(path)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", type=Path)
    parser.add_argument("--repeat", type=int, default=8)
    parser.add_argument("--rounds", type=int, default=3, help="bare/ingest pairs measured")
    parser.add_argument("--jpeg", action="store_true", help="JPEG frames instead of raw rgb8")
    parser.add_argument("--several", nargs="?", type=Path, const=SAMPLES, default=None)
    parser.add_argument("--child", choices=("bare", "ingest", "ingest1"))
    args = parser.parse_args()
    if args.child:
        child(args.child, args.log)
        return
    if args.several:
        several(args.several)
        return
    with tempfile.TemporaryDirectory() as folder:
        log = args.log
        if log is None:
            log = write_log(Path(folder) / "long.mcap", long_demo(args.repeat), "mcap",
                            compressed=args.jpeg)  # fmt: skip
        size_mb = log.stat().st_size / 2**20 if log.is_file() else float("nan")
        runs = [(measure("bare", log), measure("ingest", log)) for _ in range(args.rounds)]
        kind = _kind(log)
    b, i = runs[0]
    bare_rate = statistics.median(r[0]["pairs"] / r[0]["seconds"] for r in runs)
    ingest_rate = statistics.median(r[1]["pairs"] / r[1]["seconds"] for r in runs)
    ratios = [(r[1]["pairs"] / r[1]["seconds"]) / (r[0]["pairs"] / r[0]["seconds"]) for r in runs]
    cpu_ratios = [r[0]["cpu"] / r[1]["cpu"] for r in runs]  # same pairs: CPU-seconds per pair
    print(f"log: {size_mb:.0f} MB, {i['pairs']:.0f} stereo pairs ({kind})")
    print(f"bare read+decode: {bare_rate:7.1f} pairs/s   peak {b['peak_mb']:.0f} MB")
    print(f"ingest:           {ingest_rate:7.1f} pairs/s   peak {i['peak_mb']:.0f} MB")
    print(
        f"ratio ingest/bare: {statistics.median(ratios):.2f} (median of {len(runs)} alternating "
        f"rounds: {' '.join(f'{x:.2f}' for x in ratios)})"
    )
    print(
        f"CPU ratio bare/ingest: {statistics.median(cpu_ratios):.2f} (CPU seconds for the same "
        "pairs: what the throughput ratio would be on one free core)"
    )
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


def _kind(log: Path) -> str:
    """The image encoding of the log's first camera frame (jpeg, rgb8, ...)."""
    from tpi_logs.ingest.discover import discover
    from tpi_logs.logs.decode import encoding_of
    from tpi_logs.logs.read import LogReader

    with LogReader(log) as reader:
        streams = discover(log, reader.topics)
        topic = streams.cameras["left"].image
        for message in reader.messages([topic]):
            return encoding_of(reader.decode(message))
    return "?"


if __name__ == "__main__":
    main()
