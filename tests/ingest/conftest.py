"""Real logs for the ingest tests: written by the sample world's recorder into a session folder."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tpi_logs.ingest.decode import tracked_markers
from tpi_logs.logs.read import LogReader
from tpi_logs.logs.write import LogWriter
from tpi_logs.sample.record import write_log
from tpi_logs.sample.world import make_demonstration
from tpi_logs.template import CAMERAS, MARKERS

Transform = Callable[[str, str, Any], list[tuple[str, str, Any]]]


@pytest.fixture(scope="session")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two demonstrations in all formats (JPEG and raw rgb8 frames) and one task scene."""
    out = tmp_path_factory.mktemp("logs")
    demo1, demo5 = make_demonstration(1, 1), make_demonstration(5, 2)
    return {
        "mcap": write_log(out / "exp1_subj01.mcap", demo1, "mcap"),
        "ros1": write_log(out / "exp1_subj01.bag", demo1, "ros1"),
        "ros2": write_log(out / "exp1_subj01_ros2", demo1, "ros2"),
        "exp5": write_log(out / "exp5_subj02.mcap", demo5, "mcap"),
        "exp5_raw": write_log(out / "exp5_subj02_raw", demo5, "ros2-mcap", compressed=False),
        "task": write_log(out / "task_exp5_subj02.mcap", demo5, "mcap", task=True),
    }


def rewrite(src: Path, dst: Path, fmt: str, transform: Transform) -> Path:
    """Copy a log message by message through ``transform`` (decoded in, typestore objects out)."""
    with LogReader(src) as reader, LogWriter(dst, fmt) as writer:
        for message in reader.messages():
            for topic, msgtype, msg in transform(
                message.topic, message.msgtype, reader.decode(message)
            ):
                writer.write(topic, msgtype, msg, message.stamp_ns)
    return dst


def ground_truth(path: Path) -> dict[str, np.ndarray]:
    """The log's true marker pixels (raw, NaN when occluded) per camera and 3-D positions."""
    topics = {f"/tpi/ground_truth/{c}/markers": c for c in CAMERAS}
    topics["/tpi/ground_truth/markers"] = "3d"
    found: dict[str, list[np.ndarray]] = {k: [] for k in topics.values()}
    with LogReader(path) as reader:
        for message in reader.messages(topics):
            msg = reader.decode(message)
            if topics[message.topic] == "3d":
                found["3d"].append(np.array([[p.x, p.y, p.z] for p in msg.positions]))
            else:
                found[topics[message.topic]].append(tracked_markers(msg, MARKERS, "")[0])
    return {k: np.array(v) for k, v in found.items()}
