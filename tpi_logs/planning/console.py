"""The one-screen summary ``tpi-logs plan`` prints: choice, evidence, IPA, metrics, output."""

from __future__ import annotations

from tpi_logs.planning.run import PlanRun
from tpi_logs.planning.task import finite_max


def summary_lines(run: PlanRun) -> list[str]:
    """Lines for the terminal: template and score, k per camera, IPA, warnings, metrics, timing."""
    plan = run.plan
    score = plan.score
    labels = score.template.labels
    lines = [
        f"task {run.task_path} (experiment {run.labels.experiment or '?'}): "
        f"{len(plan.ranking)} templates scored, {sum(s.usable for s in plan.ranking)} usable",
        f"template {plan.template_id} (experiment {labels.experiment}, subject {labels.subject}, "
        f"trial {labels.trial}): score {score.score:.3f}, {score.verified} verified matches"
        + (", label match" if score.label_match else ""),
        f"evidence: {plan.evidence} (confidence {plan.confidence:.2f})",
        f"space {plan.space}, route {plan.options.route}, {len(plan.stamps)} steps over "
        f"{(plan.stamps[-1] - plan.stamps[0]) * 1e-9:.2f} s",
        "k: "
        + ", ".join(f"{name} {k}" for name, k in plan.k.items())
        + "; IPA iterations: "
        + ", ".join(f"{name} {p.ipa_iterations}" for name, p in plan.plans.items())
        + ("" if plan.converged else " (not converged)"),
        f"epipolar disagreement (hand): max {_or_nan(finite_max(plan.epipolar[:, -1])):.2f} px, "
        f"mean {float(abs(plan.epipolar[:, -1]).mean()):.2f} px",
    ]
    for rank, alt in enumerate(plan.alternatives, start=2):
        lines.append(f"alternative {rank}: template {alt.template_id}, score {alt.score.score:.3f}")
    if plan.metrics:
        lines.append(
            "against the human path: "
            + ", ".join(f"{name} {value:.4g}" for name, value in sorted(plan.metrics.items()))
        )
    lines += [f"warning: {w}" for w in plan.warnings]
    lines.append(
        "time: " + ", ".join(f"{stage} {seconds:.2f} s" for stage, seconds in run.timings.items())
    )
    lines.append(f"wrote {run.out_path}")
    return lines


def _or_nan(value: float | None) -> float:
    return float("nan") if value is None else value
