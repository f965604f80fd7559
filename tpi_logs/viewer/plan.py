"""Log a plan: template path, its warped image, candidate clouds, route, control pairs, IPA steps.

Static entities hold the whole paths so they are always visible; on the timelines each step
(``frame`` = step index, ``stamp`` = the planned stamp) shows that step's cloud of candidates,
its mapped (sub-pixel) point and the routed point, so a user can play the plan against the scene.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import rerun as rr

from tpi_logs.errors import TpiError
from tpi_logs.viewer.layout import PLAN_COLOURS, marker_colour, marker_names, set_step_time
from tpi_logs.viewer.model import log_waypoints_3d, points, strips


def as_markers(path: np.ndarray) -> np.ndarray:
    """A (p, d) path as (p, 1, d); (p, m, d) unchanged."""
    path = np.asarray(path, dtype=np.float64)
    return path[:, None, :] if path.ndim == 2 else path


def plan_root(camera: str | None) -> str:
    """``plan/<camera>`` for an image-space plan, ``world/plan`` for a 3-D one."""
    return f"plan/{camera}" if camera else "world/plan"


def cloud_steps(cloud: Any, steps: int) -> list[np.ndarray]:
    """The candidates of each step as (n, d) arrays, all markers together.

    ``cloud`` is the planner's ``Cloud`` (``points()`` (p, [m,] S**d, d) and ``valid``) or a
    sequence of per-step arrays.
    """
    if hasattr(cloud, "points") and hasattr(cloud, "valid"):
        positions, valid = np.asarray(cloud.points()), np.asarray(cloud.valid, dtype=bool)
        d = positions.shape[-1]
        return [positions[i][valid[i]].reshape(-1, d) for i in range(steps)]
    return [np.asarray(c, dtype=np.float64).reshape(-1, np.shape(c)[-1]) for c in cloud]


def log_plan(
    rec: rr.RecordingStream,
    plan: Any,
    *,
    camera: str | None,
    stamps: np.ndarray,
    template_path: np.ndarray | None = None,
    names: Sequence[str] = (),
    waypoints: np.ndarray | None = None,
    tolerances: np.ndarray | float | None = None,
    obstacles: np.ndarray | None = None,
    metrics: Mapping[str, float] | None = None,
) -> str:
    """Log one plan of ``camera`` (None: a 3-D plan) at the planned ``stamps``; returns its root.

    ``plan`` is :class:`tpi_logs.imitation.Plan`: ``path``/``mapped`` (p, [m,] d), ``cloud``,
    the control pairs, ``bending_energy``, ``ipa_iterations``, ``converged``, ``warnings``.
    ``waypoints`` (w, d) with ``tolerances``, ``obstacles`` (o, d + 1) as centre and radius;
    ``metrics`` (e.g. APD, MSD, R² against a human path) are logged beside the plan's own.
    """
    route, mapped = as_markers(plan.path), as_markers(plan.mapped)
    steps = len(route)
    stamps = np.asarray(stamps, dtype=np.int64)
    if len(stamps) != steps:
        raise TpiError(f"plan has {steps} steps but {len(stamps)} stamps were given")
    root = plan_root(camera)
    names = marker_names(route.shape[1], names)
    colours = [marker_colour(n) for n in names]
    paths = {"route": route, "mapped": mapped}
    if template_path is not None:
        paths["template"] = as_markers(template_path)
    for kind, path in paths.items():
        for index, name in enumerate(names):
            rec.log(
                f"{root}/{kind}/{name}",
                strips([path[:, index]], colors=PLAN_COLOURS[kind]),
                static=True,
            )
    _log_control_pairs(rec, root, *control_pairs(plan))
    _log_constraints(rec, root, route.shape[-1], waypoints, tolerances, obstacles)
    for iteration, path in enumerate(getattr(plan, "ipa_paths", ()) or (), start=1):
        rec.log(
            f"{root}/ipa/{iteration}",
            strips(list(as_markers(path).transpose(1, 0, 2))),
            static=True,
        )
    clouds = cloud_steps(plan.cloud, steps)
    small = 1.0 if route.shape[-1] == 2 else 0.002
    for step in range(steps):
        set_step_time(rec, step, int(stamps[step]))
        rec.log(
            f"{root}/cloud", points(clouds[step], colors=PLAN_COLOURS["cloud"], radii=small * 0.3)
        )
        rec.log(
            f"{root}/step/mapped",
            points(mapped[step], colors=PLAN_COLOURS["mapped"], radii=small * 0.6),
        )
        rec.log(
            f"{root}/step/route", points(route[step], colors=colours, labels=names, radii=small)
        )
    _log_metrics(rec, camera or "world", plan, metrics or {}, stamps)
    return root


def control_pairs(plan: Any) -> tuple[np.ndarray, np.ndarray]:
    """The plan's (k, d) template and task control points."""
    for source, target in (("template_points", "task_points"), ("sources", "targets")):
        if hasattr(plan, source) and hasattr(plan, target):
            return np.asarray(getattr(plan, source)), np.asarray(getattr(plan, target))
    pairs = getattr(plan, "control_pairs", None)
    if pairs is None:
        raise TpiError("plan holds no control pairs")
    if hasattr(pairs, "template") and hasattr(pairs, "task"):
        return np.asarray(pairs.template), np.asarray(pairs.task)
    pairs = np.asarray(pairs, dtype=np.float64)
    return pairs[:, 0], pairs[:, 1]


def _log_control_pairs(
    rec: rr.RecordingStream, root: str, template: np.ndarray, task: np.ndarray
) -> None:
    """Each pair as a segment template → task, with its two ends as points."""
    if not len(template):
        return
    segments = [np.stack([a, b]) for a, b in zip(template, task, strict=True)]
    labels = [str(i) for i in range(len(template))]
    rec.log(
        f"{root}/control_pairs",
        strips(segments, colors=PLAN_COLOURS["mapped"], labels=labels),
        static=True,
    )
    rec.log(
        f"{root}/control_pairs/template",
        points(template, colors=PLAN_COLOURS["template"], radii=2.0),
        static=True,
    )
    rec.log(
        f"{root}/control_pairs/task",
        points(task, colors=PLAN_COLOURS["route"], radii=2.0),
        static=True,
    )


def _log_constraints(
    rec: rr.RecordingStream,
    root: str,
    dim: int,
    waypoints: np.ndarray | None,
    tolerances: np.ndarray | float | None,
    obstacles: np.ndarray | None,
) -> None:
    """Waypoints (with their tolerance as radius) and obstacles (discs/spheres)."""
    waypoints = np.zeros((0, dim)) if waypoints is None else np.asarray(waypoints, float)
    obstacles = np.zeros((0, dim + 1)) if obstacles is None else np.asarray(obstacles, float)
    if dim == 3:
        log_waypoints_3d(rec, root, waypoints, obstacles.reshape(-1, 4))
        return
    if len(waypoints):
        radii = None if tolerances is None else np.broadcast_to(tolerances, len(waypoints))
        rec.log(
            f"{root}/waypoints",
            points(waypoints, radii=radii, colors=PLAN_COLOURS["waypoints"]),
            static=True,
        )
    if len(obstacles):
        obstacles = obstacles.reshape(-1, 3)
        rec.log(
            f"{root}/obstacles",
            rr.Points2D(obstacles[:, :2], radii=obstacles[:, 2], colors=PLAN_COLOURS["obstacles"]),
            static=True,
        )


def _log_metrics(
    rec: rr.RecordingStream, space: str, plan: Any, metrics: Mapping[str, float], stamps: np.ndarray
) -> None:
    """Scalars at the plan's first and last stamp (a segment over the plan), warnings as text."""
    values = {
        "bending_energy": float(plan.bending_energy),
        "control_pairs": float(len(control_pairs(plan)[0])),
        "ipa_iterations": float(plan.ipa_iterations),
        **{name: float(value) for name, value in metrics.items()},
    }
    for step in sorted({0, len(stamps) - 1}):
        set_step_time(rec, step, int(stamps[step]))
        for name, value in values.items():
            rec.log(f"metrics/{space}/{name}", rr.Scalars(value))
    summary = ", ".join(f"{n} {v:.4g}" for n, v in values.items())
    level = rr.TextLogLevel.INFO if plan.converged else rr.TextLogLevel.WARN
    rec.log("log", rr.TextLog(f"plan {space}: {summary}, converged {plan.converged}", level=level))
    for warning in plan.warnings:
        rec.log("log", rr.TextLog(f"plan {space}: {warning}", level=rr.TextLogLevel.WARN))
