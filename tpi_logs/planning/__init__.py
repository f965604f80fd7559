"""``tpi-logs plan``: a task log → template selection → imitation per camera → 3-D → output log.

``plan_task`` is the pure pipeline, ``write_planned_log`` the write-back, ``run_plan`` both with
the reading of the task and the store (channels: ``schemas/README.md``).
"""

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tpi_logs.planning.console import summary_lines
    from tpi_logs.planning.run import PlanRun, TaskInput, load_templates, read_task, run_plan
    from tpi_logs.planning.task import PlanOptions, TaskPlan, camera_mismatch, plan_task
    from tpi_logs.planning.writeback import default_output, write_planned_log

_HOME = {
    "summary_lines": "console",
    "PlanRun": "run", "TaskInput": "run", "load_templates": "run", "read_task": "run",
    "run_plan": "run",
    "PlanOptions": "task", "TaskPlan": "task", "camera_mismatch": "task", "plan_task": "task",
    "default_output": "writeback", "write_planned_log": "writeback",
}  # fmt: skip
"""Where each name lives: imported on first use, so that importing one submodule (``task``, as
the evaluation does) does not import the reading and writing of logs."""


def __getattr__(name: str) -> Any:
    if name in _HOME:  # the import statement's machinery (-X importtime lists it)
        return getattr(__import__(f"tpi_logs.planning.{_HOME[name]}", fromlist=[name]), name)
    raise AttributeError(f"module 'tpi_logs.planning' has no attribute {name!r}")


__all__ = [
    "PlanOptions",
    "PlanRun",
    "TaskInput",
    "TaskPlan",
    "camera_mismatch",
    "default_output",
    "load_templates",
    "plan_task",
    "read_task",
    "run_plan",
    "summary_lines",
    "write_planned_log",
]
