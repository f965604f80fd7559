"""``tpi-logs plan``: a task log → template selection → imitation per camera → 3-D → output log.

``plan_task`` is the pure pipeline, ``write_planned_log`` the write-back, ``run_plan`` both with
the reading of the task and the store (channels: ``schemas/README.md``).
"""

from tpi_logs.planning.console import summary_lines
from tpi_logs.planning.run import PlanRun, TaskInput, load_templates, read_task, run_plan
from tpi_logs.planning.task import PlanOptions, TaskPlan, camera_mismatch, plan_task
from tpi_logs.planning.writeback import default_output, write_planned_log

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
