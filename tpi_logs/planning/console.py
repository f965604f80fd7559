"""What ``tpi-logs plan`` prints: a short table of the choice, then IPA, waypoints and metrics.

``plan_facts`` is the same as data (``plan --json``): the templates ranked with their labels and
scores and what each became (the plan, a fused source with its weight, an alternative), the
waypoints met or missed, the metrics with their units, warnings, timings and the output.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tpi_logs.imitation.select import fusion_weights
from tpi_logs.ingest.planned import FUSION_NOTE
from tpi_logs.labels import METRIC_NAMES, SPACE_UNITS, fixed, key_unit, split_key
from tpi_logs.planning.run import PlanRun
from tpi_logs.planning.task import finite_max


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def plan_facts(run: PlanRun) -> dict[str, Any]:
    """Everything the summary shows, as plain JSON-able data."""
    plan = run.plan
    sources = list(plan.template_ids)
    weights = {}
    if len(sources) > 1:
        used = {s.template.id: s for s in plan.ranking}
        raw = fusion_weights([used[i] for i in sources])
        weights = {i: w / sum(raw) for i, w in zip(sources, raw, strict=True)}
    alternatives = {alt.template_id: rank for rank, alt in enumerate(plan.alternatives, start=2)}
    shown = max(len(sources), len(plan.alternatives) + 1)
    templates = []
    for rank, score in enumerate(plan.ranking[:shown], start=1):
        tid = score.template.id
        if tid in weights:
            role = f"fused, weight {weights[tid]:.3f}"
        elif tid == plan.template_id:
            role = "plan"
        elif tid in alternatives:
            role = f"alternative {alternatives[tid]}"
        else:
            role = ""
        labels = score.template.labels
        templates.append({
            "rank": rank, "id": tid, "experiment": labels.experiment, "subject": labels.subject,
            "trial": labels.trial, "score": round(float(score.score), 6),
            "verified_matches": int(score.verified), "label_match": bool(score.label_match),
            "usable": score.usable, "problem": score.problem, "role": role,
        })  # fmt: skip
    waypoints = []
    for name, made in plan.plans.items():
        for i, met in enumerate(np.asarray(made.waypoints_met, dtype=bool)):
            waypoints.append({"plan": name, "waypoint": i, "met": bool(met)})
    metrics = [
        {"key": key, "metric": split_key(key)[0], "basis": split_key(key)[1],
         "space": split_key(key)[2], "value": value, "unit": key_unit(key)}
        for key, value in sorted(plan.metrics.items())
    ]  # fmt: skip
    info = [w for w in plan.warnings if FUSION_NOTE.match(w)]
    return {
        "task": str(run.task_path),
        "task_experiment": run.labels.experiment,
        "templates_scored": len(plan.ranking),
        "templates_usable": sum(s.usable for s in plan.ranking),
        "template": plan.template_id,
        "templates": templates,
        "fusion": (
            {"sources": sources, "weights": [weights[i] for i in sources]} if weights else None
        ),
        "evidence": plan.evidence,
        "confidence": plan.confidence,
        "space": plan.space,
        "route": plan.options.route,
        "steps": len(plan.stamps),
        "duration_s": round((int(plan.stamps[-1]) - int(plan.stamps[0])) * 1e-9, 6),
        "k": dict(plan.k),
        "ipa_iterations": {name: p.ipa_iterations for name, p in plan.plans.items()},
        "converged": plan.converged,
        "waypoints": waypoints,
        "epipolar_max_px": finite_max(plan.epipolar[:, plan.hand]),
        "metrics": metrics,
        "notes": info,
        "warnings": [w for w in plan.warnings if w not in info],
        "timings_s": {stage: round(s, 3) for stage, s in run.timings.items()},
        "output": str(run.out_path),
    }


def _columns(rows: list[list[str]]) -> list[str]:
    """Rows as left-aligned columns, two spaces apart."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]


def summary_lines(run: PlanRun) -> list[str]:
    """The terminal summary: the templates table, evidence, IPA and waypoints, metrics, output."""
    facts = plan_facts(run)
    scored, usable = facts["templates_scored"], facts["templates_usable"]
    lines = [
        f"task {facts['task']} (experiment {facts['task_experiment'] or '?'}): "
        f"{_plural(scored, 'template')} scored, {usable} usable",
    ]
    rows = [["rank", "template", "exp", "subj", "trial", "score", "verified", "used as"]]
    rows += [
        [str(t["rank"]), t["id"], str(t["experiment"]), str(t["subject"]), str(t["trial"]),
         f"{t['score']:.3f}", str(t["verified_matches"]), t["role"] or t["problem"]]
        for t in facts["templates"]
    ]  # fmt: skip
    lines += ["  " + line for line in _columns(rows)]
    if facts["fusion"]:
        weights = ", ".join(f"{i} {w:.3f}" for i, w in zip(*facts["fusion"].values(), strict=True))
        lines.append(f"fusion: {len(facts['fusion']['sources'])} templates, weights {weights}")
    lines.append(
        f"evidence: {facts['evidence']} (confidence {facts['confidence']:.2f}); space "
        f"{facts['space']}, route {facts['route']}, {facts['steps']} steps over "
        f"{facts['duration_s']:.2f} s"
    )
    ipa = ", ".join(f"{name} {n}" for name, n in facts["ipa_iterations"].items())
    k = ", ".join(f"{name} {n}" for name, n in facts["k"].items())
    lines.append(
        f"IPA iterations: {ipa}" + ("" if facts["converged"] else " (not converged)") + f"; k: {k}"
    )
    lines.append("waypoints: " + _waypoint_words(facts["waypoints"]))
    epipolar = facts["epipolar_max_px"]
    lines.append(
        "epipolar disagreement (hand): max "
        + ("–" if epipolar is None else f"{epipolar:.2f}")
        + f" px, mean {float(np.nanmean(np.abs(run.plan.epipolar[:, run.plan.hand]))):.2f} px"
    )
    lines += _metric_lines(facts["metrics"])
    lines += [f"warning: {w}" for w in facts["warnings"]]
    lines.append(
        "time: " + ", ".join(f"{stage} {s:.2f} s" for stage, s in facts["timings_s"].items())
    )
    lines.append(f"wrote {facts['output']}")
    return lines


def _waypoint_words(waypoints: list[dict[str, Any]]) -> str:
    if not waypoints:
        return "none in the task"
    by_point: dict[int, list[tuple[str, bool]]] = {}
    for w in waypoints:
        by_point.setdefault(w["waypoint"], []).append((w["plan"], w["met"]))
    parts = []
    for index, plans in sorted(by_point.items()):
        missed = [name for name, met in plans if not met]
        where = ", ".join(name for name, _ in plans)
        parts.append(
            f"{index} met ({where})" if not missed else f"{index} MISSED ({', '.join(missed)})"
        )
    return "; ".join(parts)


def _metric_lines(metrics: list[dict[str, Any]]) -> list[str]:
    """APD, MSD, R² per basis (rows) and space (columns), each with its unit."""
    if not metrics:
        return ["metrics: none (the task log holds no human motion to compare with)"]
    spaces = [s for s in SPACE_UNITS if any(m["space"] == s for m in metrics)]
    values = {(m["metric"], m["basis"], m["space"]): m for m in metrics}
    rows = [["metric", "basis", *spaces]]
    for metric in ("apd", "msd", "r2"):
        for basis in ("time", "arc"):
            if any((metric, basis, s) in values for s in spaces):
                cells = []
                for space in spaces:
                    found = values.get((metric, basis, space))
                    text = fixed(None if found is None else found["value"], metric)
                    cells.append(f"{text} {found['unit']}".rstrip() if found else text)
                rows.append([METRIC_NAMES[metric], basis, *cells])
    return ["against the human path:", *("  " + line for line in _columns(rows))]
