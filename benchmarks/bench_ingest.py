"""Ingest throughput (stereo pairs/s) beside bare read-and-decode of the same log, and peak memory.

    python benchmarks/bench_ingest.py [--repeat 8] [--raw/--jpeg] [--log PATH]

Without ``--log`` it writes a long MCAP: the sample demonstration (experiment 1, subject 1)
played ``--repeat`` times back to back (stamps shifted). Each measurement runs in a fresh
process so its peak resident memory (ru_maxrss) is its own. "bare" = LogReader streaming of the
camera topics, CDR decoding and image decoding to RGB; "ingest" = the whole ``ingest`` of that
log into a new SQLite store.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from tpi_logs.sample.record import write_log
from tpi_logs.sample.world import FRAME_NS, make_demonstration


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
    from tpi_logs.ingest.decode import image_rgb
    from tpi_logs.ingest.discover import discover
    from tpi_logs.logs.read import LogReader

    start = time.perf_counter()
    frames = 0
    with LogReader(path) as reader:
        streams = discover(path, reader.topics)
        images = [c.image for c in streams.cameras.values()]
        for message in reader.messages(images):
            image_rgb(reader.decode(message), message.topic)
            frames += 1
    return {"seconds": time.perf_counter() - start, "pairs": frames / 2}


def ingest(path: Path) -> dict[str, float]:
    from tpi_logs.ingest.run import ingest_paths

    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        [outcome] = ingest_paths([path], Path(folder) / "store.sqlite")
        seconds = time.perf_counter() - start
    if outcome.status != "ingested":
        raise SystemExit(f"ingest failed: {outcome.reason}")
    return {"seconds": seconds, "pairs": outcome.steps}


def child(mode: str, path: Path) -> None:
    result = (bare if mode == "bare" else ingest)(path)
    result["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(result))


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
    parser.add_argument("--jpeg", action="store_true", help="JPEG frames instead of raw rgb8")
    parser.add_argument("--child", choices=("bare", "ingest"))
    args = parser.parse_args()
    if args.child:
        child(args.child, args.log)
        return
    with tempfile.TemporaryDirectory() as folder:
        log = args.log
        if log is None:
            log = write_log(Path(folder) / "long.mcap", long_demo(args.repeat), "mcap",
                            compressed=args.jpeg)  # fmt: skip
        size_mb = log.stat().st_size / 2**20 if log.is_file() else float("nan")
        b, i = measure("bare", log), measure("ingest", log)
    bare_rate, ingest_rate = b["pairs"] / b["seconds"], i["pairs"] / i["seconds"]
    print(
        f"log: {size_mb:.0f} MB, {i['pairs']:.0f} stereo pairs ({'jpeg' if args.jpeg else 'rgb8'})"
    )
    print(f"bare read+decode: {bare_rate:7.1f} pairs/s   peak {b['peak_mb']:.0f} MB")
    print(f"ingest:           {ingest_rate:7.1f} pairs/s   peak {i['peak_mb']:.0f} MB")
    print(f"ratio ingest/bare: {ingest_rate / bare_rate:.2f}")


if __name__ == "__main__":
    main()
