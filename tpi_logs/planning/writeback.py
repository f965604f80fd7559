"""The planned log: every message of the task log copied byte for byte (its metadata, how each
channel was published, and an MCAP task's attachments too), plus the plan channels.

The output has the input's format (MCAP, ROS 2 bag, ROS 1 bag), appears only when complete
(``LogWriter`` writes to a temporary sibling and publishes it exclusively, :mod:`tpi_logs.atomic`),
never replaces the input, and replaces an existing output only with ``force`` (a file, or a ROS 2
bag folder; any other folder is refused).
"""

from __future__ import annotations

from pathlib import Path

from tpi_logs import atomic
from tpi_logs.errors import OutputError
from tpi_logs.logs.formats import LogFormat
from tpi_logs.logs.read import LogReader, detect_format
from tpi_logs.logs.write import DEMO_INFO, LABELS_METADATA, LogWriter, is_bag_folder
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
    """Refuse to write over the input (or a folder holding it), into it (a ROS 2 bag folder),
    over an existing output without ``force``, and over any folder but a ROS 2 bag even with it."""
    task_path, out_path = Path(task_path), Path(out_path)
    task, out = task_path.resolve(), out_path.resolve()
    if out_path.exists():
        if out == task:
            raise OutputError(out_path, "is the task log itself; choose another --out")
        if task.is_relative_to(out):
            raise OutputError(out_path, f"holds the task log {task_path}; choose another --out")
    atomic.check_outside(out_path, [task_path], what="the task log", flag="--out")
    fmt = detect_format(task_path)
    _check_suffix(out_path, fmt)
    atomic.check_output(out_path, overwrite=force, replaceable=is_bag_folder, folder=fmt.is_folder)


_NAMED = {".mcap": "an MCAP file", ".bag": "a ROS 1 bag", ".db3": "a ROS 2 bag's database"}
"""What a log's name says it holds (other tools open a log by its suffix)."""
_KINDS = {
    LogFormat.MCAP: ("an MCAP file", ".mcap"),
    LogFormat.ROS1: ("a ROS 1 bag", ".bag"),
    LogFormat.ROS2: ("a ROS 2 bag folder", ""),
    LogFormat.ROS2_MCAP: ("a ROS 2 bag folder", ""),
}


def _check_suffix(out_path: Path, fmt: LogFormat) -> None:
    """Refuse an ``--out`` whose suffix names another format than the task's (the plan is
    written in the task's format, and rosbag, ``ros2 bag``, Foxglove or rerun would take an
    MCAP named ``.bag`` for a broken bag)."""
    named = _NAMED.get(out_path.suffix.lower())
    kind, suffix = _KINDS[fmt]
    if named is not None and out_path.suffix.lower() != suffix:
        name = f"name it {suffix}" if suffix else "name the folder without a log suffix"
        raise OutputError(
            out_path,
            f"names {named}, but the plan is written as {kind}, like the task ({name})",
        )


def write_planned_log(task_path: Path, out_path: Path, task_plan: TaskPlan, *, force: bool) -> Path:
    """Copy ``task_path`` to ``out_path`` in its own format and add the ``/tpi/plan/…`` channels."""
    task_path, out_path = Path(task_path), Path(out_path)
    check_output(task_path, out_path, force=force)
    fmt = detect_format(task_path)
    with LogReader(task_path) as reader, LogWriter(out_path, fmt, overwrite=force) as writer:
        for message in reader.messages():  # each channel as it was published (QoS, latching)
            writer.write_raw(message, reader.publishing.get(message.topic))
        labelled = any(t.msgtype == DEMO_INFO for t in reader.topics.values())
        for name, data in reader.metadata.items():
            if not (labelled and name == LABELS_METADATA):  # copying DemoInfo rewrote it
                writer.set_metadata(name, data)
        for attachment in reader.attachments():  # an MCAP task's files (bags hold none)
            writer.attach(attachment)
        for out in plan_messages(task_plan):
            if isinstance(out.message, bytes):
                writer.write_cdr(out.topic, out.msgtype, out.message, out.stamp_ns)
            else:
                writer.write(out.topic, out.msgtype, out.message, out.stamp_ns)
    return out_path
