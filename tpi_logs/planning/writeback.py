"""The planned log: every message of the task log copied byte for byte, plus the plan channels.

The output has the input's format (MCAP, ROS 2 bag, ROS 1 bag), appears only when complete
(``LogWriter`` writes to a temporary sibling and renames) and never replaces the input.
"""

from __future__ import annotations

from pathlib import Path

from tpi_logs.errors import TpiError
from tpi_logs.logs.read import LogReader, detect_format
from tpi_logs.logs.write import DEMO_INFO, LABELS_METADATA, LogWriter
from tpi_logs.planning.messages import plan_messages
from tpi_logs.planning.task import TaskPlan

SUFFIX = ".planned"


def default_output(task_path: Path) -> Path:
    """Beside the task, with ``.planned`` before the extension: ``a.mcap`` → ``a.planned.mcap``;
    a ROS 2 bag folder ``a_ros2`` → ``a_ros2.planned``."""
    task_path = Path(task_path)
    if task_path.is_dir():
        return task_path.with_name(task_path.name + SUFFIX)
    return task_path.with_name(task_path.stem + SUFFIX + task_path.suffix)


def check_output(task_path: Path, out_path: Path, *, force: bool) -> None:
    """Refuse to write over the input, or over an existing output without ``force``."""
    task_path, out_path = Path(task_path), Path(out_path)
    if out_path.exists() and out_path.resolve() == task_path.resolve():
        raise TpiError(f"{out_path}: is the task log itself; choose another --out")
    if out_path.exists() and not force:
        raise TpiError(f"{out_path}: exists (use --force to overwrite)")


def write_planned_log(task_path: Path, out_path: Path, task_plan: TaskPlan, *, force: bool) -> Path:
    """Copy ``task_path`` to ``out_path`` in its own format and add the ``/tpi/plan/…`` channels."""
    task_path, out_path = Path(task_path), Path(out_path)
    check_output(task_path, out_path, force=force)
    fmt = detect_format(task_path)
    with LogReader(task_path) as reader, LogWriter(out_path, fmt) as writer:
        for message in reader.messages():
            writer.write_raw(message)
        labelled = any(t.msgtype == DEMO_INFO for t in reader.topics.values())
        for name, data in reader.metadata.items():
            if not (labelled and name == LABELS_METADATA):  # copying DemoInfo rewrote it
                writer.set_metadata(name, data)
        for out in plan_messages(task_plan):
            writer.write(out.topic, out.msgtype, out.message, out.stamp_ns)
    return out_path
