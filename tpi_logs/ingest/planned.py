"""What ``tpi-logs info`` says about a planned log: the plan it holds, from ``/tpi/plan/info``.

A log written by ``tpi-logs plan`` carries one ``tpi_msgs/msg/PlanInfo`` for the plan and one per
alternative (``/tpi/plan/alternatives/<rank>/info``); ``planned_summary`` reads only those
messages (a few hundred bytes), so it is cheap to call beside ``info.describe``.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

from tpi_logs.logs.read import LogReader

PLAN_INFO = "/tpi/plan/info"
PLAN_INFO_TYPE = "tpi_msgs/msg/PlanInfo"
FUSION_NOTE = re.compile(r"^(\w+: )?fused \d+ templates, weights")
"""The planner's note on a fused plan's weights: information, shown as such, not a warning."""


@dataclass(frozen=True)
class PlanFacts:
    """One plan of a planned log (the plan itself: ``rank`` 1; alternatives 2, 3, …)."""

    topic: str
    rank: int
    template_id: str
    generator: str
    space: str
    route: str
    lam: float
    radius: float
    k: int
    ipa_iterations: int
    converged: bool
    metrics: dict[str, float | None] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    parameters: dict[str, object] = field(default_factory=dict)

    def to_json(self) -> dict[str, object]:
        return asdict(self)


def _rank(topic: str) -> int:
    if topic == PLAN_INFO:
        return 1
    parts = topic.strip("/").split("/")  # tpi/plan/alternatives/<rank>/info
    return int(parts[3]) if len(parts) == 5 and parts[3].isdigit() else 0


def planned_summary(path: Path) -> list[PlanFacts]:
    """The plans recorded in the log at ``path``, the plan first; ``[]`` for an unplanned log."""
    with LogReader(Path(path)) as reader:
        topics = [
            t
            for t, info in reader.topics.items()
            if info.msgtype == PLAN_INFO_TYPE and t.startswith("/tpi/plan/") and _rank(t)
        ]
        found = []
        for message in reader.messages(topics):
            msg = reader.decode(message)
            try:
                parameters = json.loads(str(msg.parameters_json) or "{}")
            except json.JSONDecodeError:
                parameters = {}
            metrics = {
                str(n): (float(v) if math.isfinite(float(v)) else None)
                for n, v in zip(msg.metric_names, msg.metric_values, strict=False)
            }
            found.append(
                PlanFacts(
                    topic=message.topic,
                    rank=_rank(message.topic),
                    template_id=str(msg.template_id),
                    generator=str(msg.generator),
                    space=str(msg.space),
                    route=str(msg.route),
                    lam=float(msg.lam),
                    radius=float(msg.radius),
                    k=int(msg.k),
                    ipa_iterations=int(msg.ipa_iterations),
                    converged=bool(msg.converged),
                    metrics=metrics,
                    warnings=[str(w) for w in msg.warnings],
                    parameters=parameters if isinstance(parameters, dict) else {},
                )
            )
    return sorted(found, key=lambda p: p.rank)


def plan_lines(plans: list[PlanFacts]) -> list[str]:
    """A few lines per plan for the terminal: template, how it was made, IPA, metrics, warnings."""
    from tpi_logs.labels import fixed, key_label, split_key

    lines = []
    for plan in plans:
        what = "plan" if plan.rank == 1 else f"alternative {plan.rank}"
        lines.append(
            f"{what}: template {plan.template_id}, {plan.space} space, route {plan.route}, "
            f"λ {plan.lam:g}, radius {plan.radius:g}, k {plan.k}, {plan.ipa_iterations} IPA "
            f"iterations ({'converged' if plan.converged else 'not converged'}); by "
            f"{plan.generator or 'unknown'}"
        )
        for key, value in sorted(plan.metrics.items()):
            lines.append(f"  {key_label(key)}: {fixed(value, split_key(key)[0])}")
        lines += [
            f"  {'fusion' if FUSION_NOTE.match(w) else 'warning'}: {w}" for w in plan.warnings
        ]
    return lines
