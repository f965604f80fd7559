"""The sample logs' ground truth, for accuracy checks only.

This is the one module of tpi-logs that reads ``/tpi/ground_truth/*`` (the log contract keeps
those topics away from ingest, plan and the viewer's detection); tests and the accuracy
benchmark call it to measure tracking and triangulation error.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tpi_logs.logs.decode import tracked_markers
from tpi_logs.logs.read import LogReader
from tpi_logs.template import CAMERAS, MARKERS


def read_ground_truth(path: Path) -> dict[str, np.ndarray]:
    """Per camera the true raw marker pixels (p, m, 2), NaN where hidden; ``"3d"``: (p, m, 3) m."""
    topics = {f"/tpi/ground_truth/{c}/markers": c for c in CAMERAS}
    topics["/tpi/ground_truth/markers"] = "3d"
    found: dict[str, list[np.ndarray]] = {k: [] for k in topics.values()}
    with LogReader(Path(path)) as reader:
        for message in reader.messages(topics):
            msg = reader.decode(message)
            if topics[message.topic] == "3d":
                found["3d"].append(np.array([[p.x, p.y, p.z] for p in msg.positions]))
            else:
                found[topics[message.topic]].append(tracked_markers(msg, MARKERS, "")[0])
    return {k: np.array(v) for k, v in found.items()}
