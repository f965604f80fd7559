"""The planner of the paper: warp, candidate cloud, minimum-energy route, plan adjustment.

The route solver is ``tpi_logs.imitation.route.route`` (not re-exported, so that the name
``tpi_logs.imitation.route`` stays the module).
"""

from tpi_logs.imitation.adjust import Obstacle, Waypoint
from tpi_logs.imitation.cloud import Cloud, candidate_cloud
from tpi_logs.imitation.plan import imitate, imitate_batch
from tpi_logs.imitation.result import Plan
from tpi_logs.imitation.warp import Warp, WarpBatch, fit_warp, fit_warps

__all__ = [
    "Cloud",
    "Obstacle",
    "Plan",
    "Warp",
    "WarpBatch",
    "Waypoint",
    "candidate_cloud",
    "fit_warp",
    "fit_warps",
    "imitate",
    "imitate_batch",
]
