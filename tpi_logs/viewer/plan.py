"""Log a plan: template path, its warped image, candidate clouds, route, control pairs, IPA steps.

Static entities hold the whole paths so they are always visible; on the timelines each step
(``frame`` = step index, ``stamp`` = the planned stamp) shows that step's cloud of candidates,
its mapped (sub-pixel) point and the routed point, so a user can play the plan against the scene.
An image plan is drawn twice: in rectified px under ``plan/<camera>`` (the planner's numbers,
beside the template's control points) and in raw px on the camera's frames under
``world/rig/<camera>/plan`` (:func:`log_plan_on_image`), where it plays against the scene.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from tpi_logs.errors import TpiError
from tpi_logs.template import Calibration
from tpi_logs.viewer.layout import (
    PLAN_COLOURS,
    camera_entity,
    log_facts,
    marker_colour,
    marker_names,
    set_step_time,
)
from tpi_logs.viewer.model import log_waypoints_3d, points, strips
from tpi_logs.vision.undistort import distort_points

if TYPE_CHECKING:  # the viewer shows plans, it never runs the planner
    from tpi_logs.imitation.adjust import Obstacle, Waypoint
    from tpi_logs.imitation.result import Plan


def as_markers(path: np.ndarray) -> np.ndarray:
    """A (p, d) path as (p, 1, d); (p, m, d) unchanged."""
    path = np.asarray(path, dtype=np.float64)
    return path[:, None, :] if path.ndim == 2 else path


def plan_root(camera: str | None) -> str:
    """``plan/<camera>`` for an image-space plan, ``world/plan`` for a 3-D one."""
    return f"plan/{camera}" if camera else "world/plan"


def image_root(camera: str) -> str:
    """Where a plan is drawn on the camera's raw frames: ``world/rig/<camera>/plan``."""
    return f"{camera_entity(camera)}/plan"


def log_plan(
    rec: rr.RecordingStream,
    plan: Plan,
    *,
    camera: str | None,
    stamps: np.ndarray,
    template_path: np.ndarray | None = None,
    names: Sequence[str] = (),
    waypoints: Sequence[Waypoint] = (),
    obstacles: Sequence[Obstacle] = (),
    iterations: Sequence[np.ndarray] = (),
    metrics: Mapping[str, float] | None = None,
    calibration: Calibration | None = None,
) -> str:
    """Log one plan of ``camera`` (None: a 3-D plan) at the planned ``stamps``; returns its root.

    ``template_path`` is the path that was imitated, ``waypoints``/``obstacles`` those given to
    ``imitate``, ``iterations`` the routes after each IPA re-warp (``Plan.routes``), logged
    as ``ipa/<iteration>``; ``metrics`` (e.g. APD, MSD, R² against a human path) go beside the
    plan's own (bending energy, control pairs, IPA iterations). With the camera's
    ``calibration`` an image plan is also drawn on its raw frames (:func:`log_plan_on_image`).
    """
    route, mapped = as_markers(plan.path), as_markers(plan.mapped)
    steps = len(route)
    stamps = np.asarray(stamps, dtype=np.int64)
    if len(stamps) != steps:
        raise TpiError(f"plan has {steps} steps but {len(stamps)} stamps were given")
    root = plan_root(camera)
    names = marker_names(route.shape[1], names)
    template = None if template_path is None else as_markers(template_path)
    _log_paths(rec, root, {"route": route, "mapped": mapped, "template": template}, names)
    _log_control_pairs(rec, root, plan.control_source, plan.control_target)
    _log_constraints(rec, root, route.shape[-1], waypoints, obstacles)
    _log_iterations(rec, root, [as_markers(route) for route in iterations], names)
    clouds = plan.cloud.steps()
    small = 1.0 if route.shape[-1] == 2 else 0.002
    _log_steps(rec, root, stamps, route, mapped, clouds, names, small)
    if camera is not None and calibration is not None:
        log_plan_on_image(
            rec,
            camera,
            calibration,
            stamps=stamps,
            route=plan.path,
            mapped=plan.mapped,
            clouds=clouds,
            control_points=plan.control_target,
            names=names,
            iterations=list(iterations),
        )
    _log_metrics(rec, camera or "world", plan, metrics or {}, stamps)
    return root


def log_plan_on_image(
    rec: rr.RecordingStream,
    camera: str,
    calibration: Calibration,
    *,
    stamps: np.ndarray,
    route: np.ndarray,
    mapped: np.ndarray | None = None,
    clouds: Sequence[np.ndarray] = (),
    control_points: np.ndarray | None = None,
    names: Sequence[str] = (),
    iterations: Sequence[np.ndarray] = (),
) -> str:
    """Draw a plan given in rectified px on ``camera``'s raw frames; returns the entity root.

    Every position goes through ``distort_points`` (the frames are raw, distorted) to
    ``world/rig/<camera>/plan``: static ``route/<marker>``, ``mapped/<marker>``,
    ``control_points`` (the task's) and ``ipa/<iteration>`` (the routed path of each IPA step);
    per step, at ``stamps``, ``cloud`` (``clouds[step]``), ``step/mapped`` and ``step/route``.
    """
    raw_route = distort_points(as_markers(route), calibration)
    raw_mapped = None if mapped is None else distort_points(as_markers(mapped), calibration)
    stamps = np.asarray(stamps, dtype=np.int64)
    if len(stamps) != len(raw_route) or (len(clouds) and len(clouds) != len(raw_route)):
        raise TpiError(
            f"plan on the {camera} image: {len(raw_route)} steps, {len(stamps)} stamps, "
            f"{len(clouds)} clouds"
        )
    root = image_root(camera)
    names = marker_names(raw_route.shape[1], names)
    _log_paths(rec, root, {"route": raw_route, "mapped": raw_mapped}, names)
    if control_points is not None and len(control_points):
        raw_control = distort_points(control_points, calibration)
        rec.log(
            f"{root}/control_points",
            points(raw_control, colors=PLAN_COLOURS["route"], radii=2.0),
            static=True,
        )
    raw_iterations = [distort_points(as_markers(path), calibration) for path in iterations]
    _log_iterations(rec, root, raw_iterations, names)
    raw_clouds = [distort_points(cloud, calibration) for cloud in clouds]
    _log_steps(rec, root, stamps, raw_route, raw_mapped, raw_clouds, names, 1.0)
    return root


def _log_paths(
    rec: rr.RecordingStream, root: str, paths: Mapping[str, np.ndarray | None], names: list[str]
) -> None:
    """Each given (p, m, d) path as one static line strip per marker: ``<root>/<kind>/<name>``."""
    for kind, path in paths.items():
        for index, name in enumerate(names if path is not None else ()):
            rec.log(
                f"{root}/{kind}/{name}",
                strips([path[:, index]], colors=PLAN_COLOURS[kind]),
                static=True,
            )


def _log_iterations(
    rec: rr.RecordingStream, root: str, paths: Sequence[np.ndarray], names: list[str]
) -> None:
    """The routed (p, m, d) path of each IPA step, static, as ``<root>/ipa/<iteration>``."""
    colours = [marker_colour(n) for n in names]
    for iteration, path in enumerate(paths):
        strip = strips(list(path.transpose(1, 0, 2)), colors=colours)
        rec.log(f"{root}/ipa/{iteration}", strip, static=True)


def _log_steps(
    rec: rr.RecordingStream,
    root: str,
    stamps: np.ndarray,
    route: np.ndarray,
    mapped: np.ndarray | None,
    clouds: Sequence[np.ndarray],
    names: list[str],
    radius: float,
) -> None:
    """Per step, at ``stamps``: its ``cloud``, ``step/mapped`` and ``step/route`` points."""
    colours = [marker_colour(n) for n in names]
    for step, stamp in enumerate(stamps):
        set_step_time(rec, step, int(stamp))
        if len(clouds):
            rec.log(
                f"{root}/cloud",
                points(clouds[step], colors=PLAN_COLOURS["cloud"], radii=radius * 0.3),
            )
        if mapped is not None:
            rec.log(
                f"{root}/step/mapped",
                points(mapped[step], colors=PLAN_COLOURS["mapped"], radii=radius * 0.6),
            )
        rec.log(
            f"{root}/step/route",
            points(route[step], colors=colours, labels=names, radii=radius, show_labels=False),
        )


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
        strips(segments, colors=PLAN_COLOURS["mapped"], labels=labels, show_labels=False),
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
    waypoints: Sequence[Waypoint],
    obstacles: Sequence[Obstacle],
) -> None:
    """Waypoints (their tolerance as radius) and obstacles (discs or spheres, margin included)."""
    at = np.array([w.position for w in waypoints], dtype=np.float64).reshape(-1, dim)
    tolerance = np.array([w.tolerance for w in waypoints], dtype=np.float64)
    centres = np.array([o.centre for o in obstacles], dtype=np.float64).reshape(-1, dim)
    radii = np.array([o.radius + o.margin for o in obstacles], dtype=np.float64)
    if dim == 3:
        log_waypoints_3d(rec, root, at, np.hstack([centres, radii[:, None]]))
        return
    if len(at):
        rec.log(
            f"{root}/waypoints",
            points(at, radii=tolerance, colors=PLAN_COLOURS["waypoints"]),
            static=True,
        )
    if len(centres):
        rec.log(
            f"{root}/obstacles",
            points(centres, radii=radii, colors=PLAN_COLOURS["obstacles"]),
            static=True,
        )


def _log_metrics(
    rec: rr.RecordingStream,
    space: str,
    plan: Plan,
    metrics: Mapping[str, float],
    stamps: np.ndarray,
) -> str:
    """The plan's numbers as a facts table ``facts/<space>`` (they are no time series), warnings
    as text; returns the facts entity."""
    from tpi_logs.labels import fixed, key_label, split_key

    rows = [
        ("steps", f"{len(stamps)} over {(int(stamps[-1]) - int(stamps[0])) * 1e-9:.2f} s"),
        ("control pairs", str(len(plan.control_source))),
        ("bending energy", f"{float(plan.bending_energy):.4f}"),
        ("IPA iterations", f"{plan.ipa_iterations} (converged: {plan.converged})"),
        *((key_label(n), fixed(float(v), split_key(n)[0])) for n, v in sorted(metrics.items())),
    ]
    entity = log_facts(rec, space, f"plan {space}", rows, [f"warning: {w}" for w in plan.warnings])
    summary = ", ".join(f"{n} {v}" for n, v in rows)
    level = rr.TextLogLevel.INFO if plan.converged else rr.TextLogLevel.WARN
    rec.log("log", rr.TextLog(f"plan {space}: {summary}", level=level))
    for warning in plan.warnings:
        rec.log("log", rr.TextLog(f"plan {space}: {warning}", level=rr.TextLogLevel.WARN))
    return entity
