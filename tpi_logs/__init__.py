"""tpi-logs: imitate a demonstrated arm path in a new scene from one recorded demonstration.

The planner's names are loaded on first use (PEP 562), so ``tpi-logs --help`` and the commands
that do not plan do not pay for importing scipy, OpenCV and numba.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS: dict[str, str] = {
    "Obstacle": "tpi_logs.imitation.adjust",
    "Waypoint": "tpi_logs.imitation.adjust",
    "Correspondence": "tpi_logs.imitation.correspond",
    "correspond": "tpi_logs.imitation.correspond",
    "correspond_3d": "tpi_logs.imitation.correspond",
    "imitate_fused": "tpi_logs.imitation.fuse",
    "Plan": "tpi_logs.imitation.result",
    "imitate": "tpi_logs.imitation.plan",
    "imitate_batch": "tpi_logs.imitation.plan",
    "TemplateScore": "tpi_logs.imitation.select",
    "score_templates": "tpi_logs.imitation.select",
}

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

if TYPE_CHECKING:
    from tpi_logs.imitation.adjust import Obstacle, Waypoint
    from tpi_logs.imitation.correspond import Correspondence, correspond, correspond_3d
    from tpi_logs.imitation.fuse import imitate_fused
    from tpi_logs.imitation.plan import imitate, imitate_batch
    from tpi_logs.imitation.result import Plan
    from tpi_logs.imitation.select import TemplateScore, score_templates


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tpi_logs' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
