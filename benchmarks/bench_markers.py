"""Marker detection per 320x240 frame: ``detect_markers`` beside OpenCV's own segmentation.

    python benchmarks/bench_markers.py [--repeat 5] [--log sample_logs/exp1_subj01.mcap]

Frames: every camera frame of a sample demonstration, decoded once, then the same frames
JPEG-encoded (quality 90) and decoded again (JPEG noise makes more stray class pixels). "ours"
is the whole ``detect_markers`` (every colour class, largest component, sub-pixel centroid);
"OpenCV" is only its segmentation step done the plain way, ``cv2.inRange`` and
``cv2.connectedComponentsWithStats`` once per colour class, no centroid; "twin" is
``detect_markers(compiled=False)``, the kernel's numpy twin that short logs use (the same
positions, ``tpi_logs/vision/blobs_numpy.py``). Medians over
``--repeat`` passes of wall time and of this process's CPU time (the machine is shared: CPU
time is the steadier figure), with the load average.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import cv2
import numpy as np

from tpi_logs.ingest.discover import discover
from tpi_logs.logs.decode import image_rgb
from tpi_logs.logs.read import LogReader
from tpi_logs.vision.markers import DEFAULT_MARKER_CLASSES, detect_markers

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "exp1_subj01.mcap"


def frames_of(path: Path) -> list[np.ndarray]:
    with LogReader(path) as reader:
        streams = discover(path, reader.topics)
        topics = [c.image for c in streams.cameras.values()]
        return [image_rgb(reader.decode(m), m.topic) for m in reader.messages(topics)]


def jpeg(frames: list[np.ndarray]) -> list[np.ndarray]:
    out = []
    for rgb in frames:
        _, data = cv2.imencode(".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 90])
        out.append(np.ascontiguousarray(cv2.imdecode(data, cv2.IMREAD_COLOR)[..., ::-1]))
    return out


def opencv_segmentation(rgb: np.ndarray) -> None:
    yuv = cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV)
    for cls in DEFAULT_MARKER_CLASSES:
        cv2.connectedComponentsWithStats(cls.mask(yuv), connectivity=8)


def per_frame(fn, frames: list[np.ndarray], repeat: int) -> tuple[float, float]:
    """Median wall and CPU milliseconds per frame of ``fn`` over ``repeat`` passes."""
    fn(frames[0])  # compiled code loaded, caches warm
    walls, cpus = [], []
    for _ in range(repeat):
        wall, cpu = time.perf_counter(), time.process_time()
        for frame in frames:
            fn(frame)
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    n = len(frames)
    return float(np.median(walls)) / n * 1e3, float(np.median(cpus)) / n * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", type=Path, default=SAMPLE)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    cv2.setNumThreads(1)  # one core each, as ingest's workers run it
    raw = frames_of(args.log)
    print(f"{len(raw)} frames {raw[0].shape[1]}x{raw[0].shape[0]} from {args.log.name}")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for name, frames in (("raw", raw), ("jpeg q90", jpeg(raw))):
        ours = per_frame(detect_markers, frames, args.repeat)
        plain = per_frame(opencv_segmentation, frames, args.repeat)
        twin = per_frame(lambda f: detect_markers(f, compiled=False), frames, args.repeat)
        print(
            f"{name:9s} ours {ours[0]:.3f} ms wall {ours[1]:.3f} ms CPU | OpenCV inRange + "
            f"components per class {plain[0]:.3f} ms wall {plain[1]:.3f} ms CPU | "
            f"ours/OpenCV CPU {ours[1] / plain[1]:.2f} | twin {twin[1]:.3f} ms CPU"
        )
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
