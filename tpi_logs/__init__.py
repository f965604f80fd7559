"""tpi-logs: imitate a demonstrated arm path in a new scene from one recorded demonstration."""

__version__ = "0.1.0"

from tpi_logs.imitation.adjust import Obstacle, Waypoint
from tpi_logs.imitation.correspond import Correspondence, correspond, correspond_3d
from tpi_logs.imitation.fuse import imitate_fused
from tpi_logs.imitation.plan import Plan, imitate, imitate_batch
from tpi_logs.imitation.select import TemplateScore, score_templates

__all__ = [
    "Correspondence",
    "Obstacle",
    "Plan",
    "TemplateScore",
    "Waypoint",
    "__version__",
    "correspond",
    "correspond_3d",
    "imitate",
    "imitate_batch",
    "imitate_fused",
    "score_templates",
]
