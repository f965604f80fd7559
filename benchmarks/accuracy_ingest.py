"""Accuracy of ingest against the sample world's ground truth (this script reads ground truth;
ingest never does): median 2-D marker error (px) and 3-D error (mm) per marker and overall.

    python benchmarks/accuracy_ingest.py [--experiments 1-5] [--subjects 2] [--format mcap]

2-D: smoothed template paths vs. the true projections, both undistorted, over the frames where
the truth says the marker is visible; also the unsmoothed detections for comparison. 3-D:
triangulated path vs. the true marker positions, every frame.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from tpi_logs.evaluation.ground_truth import read_ground_truth
from tpi_logs.ingest.build import read_log, template_of
from tpi_logs.sample.record import log_name, write_log
from tpi_logs.sample.world import make_demonstration
from tpi_logs.template import CAMERAS, MARKERS
from tpi_logs.vision.undistort import undistort_points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiments", default="1-5")
    parser.add_argument("--subjects", type=int, default=2)
    parser.add_argument("--format", default="mcap")
    args = parser.parse_args()
    lo, _, hi = args.experiments.partition("-")
    experiments = range(int(lo), int(hi or lo) + 1)
    err2, raw2, err3 = [], [], []
    with tempfile.TemporaryDirectory() as folder:
        for e in experiments:
            for s in range(1, args.subjects + 1):
                path = write_log(Path(folder) / log_name(e, s, args.format),
                                 make_demonstration(e, s), args.format)  # fmt: skip
                reading = read_log(path)
                template, _ = template_of(reading)
                truth = read_ground_truth(path)
                stereo = template.scene.calibration
                cals = {"left": stereo.left, "right": stereo.right}
                for c in CAMERAS:
                    true_px = undistort_points(truth[c], cals[c])
                    detected = undistort_points(reading.observations.markers[c], cals[c])
                    err2.append(np.linalg.norm(template.paths[c] - true_px, axis=-1))
                    raw2.append(np.linalg.norm(detected - true_px, axis=-1))
                err3.append(np.linalg.norm(template.path_3d - truth["3d"], axis=-1) * 1000)
    e2, r2, e3 = (np.concatenate(x) for x in (err2, raw2, err3))
    n = len(list(experiments)) * args.subjects
    print(f"{n} demonstrations ({args.format}); median per marker {', '.join(MARKERS)}")
    print(f"2-D smoothed path  px: {np.nanmedian(e2):.3f}  {np.round(np.nanmedian(e2, 0), 3)}")
    print(f"2-D detections     px: {np.nanmedian(r2):.3f}  {np.round(np.nanmedian(r2, 0), 3)}")
    print(f"3-D path           mm: {np.median(e3):.2f}  {np.round(np.median(e3, 0), 2)}")


if __name__ == "__main__":
    main()
