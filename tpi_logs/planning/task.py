"""The pure planning pipeline: a task scene and stored templates → a ``TaskPlan`` (no I/O).

Steps, in the paper's order: score the templates for the task and pick the best (or fuse the K
best), find the control point pairs per camera, imitate the template path in each camera's image
(both cameras share the template's timing, so their steps correspond), triangulate the two hand
paths to 3-D and report the rows' disagreement. ``space="world"`` instead warps the triangulated
template path once in 3-D and projects the plan into both images. Waypoints and obstacles of the
task steer the Iterative Plan Adjustment. A human path recorded in the task scene gives metrics.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tpi_logs.choices import ROUTES, SPACES, Route, Space, check
from tpi_logs.errors import InvalidArgumentError, NoTemplateError, TpiError
from tpi_logs.imitation.adjust import Obstacle, Waypoint
from tpi_logs.imitation.cloud import check_cloud
from tpi_logs.imitation.correspond import (
    EVIDENCE,
    Correspondence,
    Evidence,
    correspond_3d,
    weakest,
)
from tpi_logs.imitation.fuse import STEREO_FUSION, imitate_fused
from tpi_logs.imitation.plan import imitate
from tpi_logs.imitation.result import Plan
from tpi_logs.imitation.select import TemplateScore, fusion_weights, rank_key, score_templates
from tpi_logs.metrics import keyed_metrics
from tpi_logs.template import CAMERAS, Calibration, Scene, StereoCalibration, Template, hand_index
from tpi_logs.vision.stereo import project, triangulate_path

MAX_TEMPLATES = 100
"""Most templates ``top`` and ``fuse`` may ask for (each costs one plan)."""
MAX_ITERATIONS = 1000
"""Most IPA re-warps a plan may be allowed."""
CAMERA_TOLERANCE = 0.01
"""Relative difference of focal length, principal point or baseline at which two rigs differ."""


@dataclass(frozen=True)
class PlanOptions:
    """Everything that decides a plan, recorded with it as provenance."""

    experiment: int | None = None  # label match bonus in template selection
    top: int = 1  # plan the N best templates (the first is the plan, the rest alternatives)
    fuse: int = 1  # fuse the K best templates into one plan (1: no fusion)
    space: Space = "image"  # "image": per camera in px, then triangulated; "world": one 3-D warp
    lam: float = 0.0  # warp regularisation λ (paper: 0)
    radius: float = 2.0  # cloud radius ρ in px (paper: 2)
    grid: float = 1.0  # cloud grid step in px
    world_radius: float = 0.004  # cloud radius in metres for space "world"
    world_grid: float = 0.001  # cloud grid step in metres for space "world"
    route: Route = "dp"  # "dp" (exact) or "single-pass" (the paper's eq 10)
    max_iterations: int = 10  # IPA re-warps

    def check(self) -> None:
        """Refuse options that cannot make a plan: an ``InvalidArgumentError`` naming the option."""
        check("space", self.space, SPACES)
        check("route", self.route, ROUTES)
        for name, value in (("top", self.top), ("fuse", self.fuse)):
            if not 1 <= value <= MAX_TEMPLATES:
                raise InvalidArgumentError(
                    f"{name} {value}: must be between 1 and {MAX_TEMPLATES}", argument=name
                )
        if not (math.isfinite(self.lam) and self.lam >= 0):
            raise InvalidArgumentError(
                f"lam {self.lam!r}: must be a finite number >= 0", argument="lam"
            )
        if not 1 <= self.max_iterations <= MAX_ITERATIONS:
            raise InvalidArgumentError(
                f"max_iterations {self.max_iterations}: must be between 1 and {MAX_ITERATIONS}",
                argument="max_iterations",
            )
        check_cloud(self.radius, self.grid, 2)
        check_cloud(self.world_radius, self.world_grid, 3, names=("world_radius", "world_grid"))
        if self.space == "world" and self.fuse > 1:
            raise InvalidArgumentError(
                "fuse works in image space only (space 'world' plans from one template)",
                argument="fuse",
            )


@dataclass
class TaskPlan:
    """One plan of the task: per-camera image paths, the 3-D path, timing, evidence, metrics.

    ``plans`` holds the planner's ``Plan`` per camera (space "image") or under ``"world"``;
    ``paths`` are always per camera (undistorted px; in world space the projections of the 3-D
    plan) and ``path_3d`` always in metres, so the write-back does not care how it was made.
    ``side_by_side`` is set by the caller that read the task log (``plan_task`` sees only its
    scene): the write-back then also overlays both cameras on that one topic's frames.
    """

    template_ids: tuple[str, ...]  # the template planned from (several when fused)
    score: TemplateScore  # the (best) template's selection score
    space: str
    marker_names: tuple[str, ...]
    hand: int  # the path marker (``template.hand_index``): adjusted, written back and measured
    stamps: np.ndarray  # (p,) int64 ns: task start + the template's timing
    paths: dict[str, np.ndarray]  # per camera (p, m, 2) undistorted rectified px
    path_3d: np.ndarray  # (p, m, 3) metres, left optical frame
    epipolar: np.ndarray  # (p, m) |y_left - y_right| in rectified px
    plans: dict[str, Plan]
    correspondences: dict[str, Correspondence]
    options: PlanOptions
    calibration: StereoCalibration  # the task's cameras
    constraints: dict[str, tuple[list[Waypoint], list[Obstacle]]]  # per plan, as given to IPA
    metrics: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    alternatives: list[TaskPlan] = field(default_factory=list)
    ranking: list[TemplateScore] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)  # s: matching (scoring), planning
    evidence: Evidence = "features"  # what the control pairs rest on (correspond.EVIDENCE)
    confidence: float = 1.0  # of a plan resting on that evidence (correspond.CONFIDENCE)
    side_by_side: str | None = None  # the task log's topic of both cameras' frames, left half
    # the left camera (``StreamSet.side_by_side``); None when each camera has its own topic

    @property
    def template_id(self) -> str:
        """The id recorded as the plan's template ("+"-joined when fused)."""
        return "+".join(self.template_ids)

    @property
    def ipa_iterations(self) -> int:
        """The most IPA re-warps any of the plans needed."""
        return max(p.ipa_iterations for p in self.plans.values())

    @property
    def converged(self) -> bool:
        """Every plan meets its waypoints and clears its obstacles."""
        return all(p.converged for p in self.plans.values())

    @property
    def k(self) -> dict[str, int]:
        """Control point pairs per camera (or ``world``), IPA pairs included."""
        return {name: len(p.control_source) for name, p in self.plans.items()}

    def parameters(self) -> dict[str, Any]:
        """The complete record of the run as JSON-ready values (PlanInfo's ``parameters_json``)."""
        o = self.options
        return {
            "template_ids": list(self.template_ids),
            "score": self.score.score,
            "label_match": self.score.label_match,
            "space": self.space,
            "lam": o.lam,
            "radius": o.world_radius if self.space == "world" else o.radius,
            "grid": o.world_grid if self.space == "world" else o.grid,
            "route": o.route,
            "max_iterations": o.max_iterations,
            "experiment": o.experiment,
            "top": o.top,
            "fuse": o.fuse,
            "k": self.k,
            "ipa_iterations": {n: p.ipa_iterations for n, p in self.plans.items()},
            "converged": self.converged,
            "evidence": self.evidence,
            "confidence": self.confidence,
            "epipolar_px_max": finite_max(self.epipolar[:, self.hand]),
            "metrics": self.metrics,
        }


def plan_task(
    task: Scene,
    templates: Sequence[Template],
    options: PlanOptions | None = None,
    *,
    t_start: int = 0,
    human: Any | None = None,
) -> TaskPlan:
    """Plan ``task`` from the best of ``templates`` (see the module docstring).

    ``t_start`` (ns) is the task's first stamp; the plan's steps follow the template's timing
    from there. ``human`` is a reduced motion in the task scene (``ingest`` ``Track``: stamps,
    per-camera ``paths``, ``path_3d``) to compare the plan with. A template naming the problem
    is a ``TpiError`` when none fits.
    """
    options = options or PlanOptions()
    options.check()
    if not templates:
        raise NoTemplateError("no templates to plan from (the store is empty)")
    clock = time.perf_counter()
    ranking = rank(task, templates, options.experiment)
    matching = time.perf_counter() - clock
    usable = [s for s in ranking if s.usable]
    if not usable:
        best = ranking[0]
        raise NoTemplateError(
            f"no template fits this task; best {_name(best.template)}: {best.problem}"
        )
    if options.fuse > 1:
        main = _fused(task, usable[: options.fuse], options, t_start)
    else:
        main = _single(task, usable[0], options, t_start)
    main.alternatives = [_single(task, s, options, t_start) for s in usable[1 : options.top]]
    main.ranking = ranking
    if len(usable) < max(options.top, options.fuse):
        main.warnings.append(
            f"only {len(usable)} usable templates for top {options.top}, fuse {options.fuse}"
        )
    if human is not None:
        for plan in (main, *main.alternatives):
            plan.metrics = human_metrics(plan, human)
    main.timings = {"matching": matching, "planning": time.perf_counter() - clock - matching}
    return main


def rank(task: Scene, templates: Sequence[Template], experiment: int | None) -> list[TemplateScore]:
    """``score_templates`` with templates of another camera rig marked unusable."""
    ranking = score_templates(templates, task, experiment=experiment)
    for score in ranking:
        problem = camera_mismatch(score.template.scene.calibration, task.calibration)
        if problem and score.usable:
            score.problem = problem
    return sorted(ranking, key=rank_key)


def camera_mismatch(template: StereoCalibration, task: StereoCalibration) -> str:
    """Why the template's cameras are not the task's ("" when they match within tolerance)."""
    for camera in CAMERAS:
        a, b = getattr(template, camera), getattr(task, camera)
        if (a.width, a.height) != (b.width, b.height):
            return (
                f"the template's {camera} camera is {a.width}x{a.height}, "
                f"the task's {b.width}x{b.height}"
            )
        pa, pb = a.P[:2, :3][[0, 1, 0, 1], [0, 1, 2, 2]], b.P[:2, :3][[0, 1, 0, 1], [0, 1, 2, 2]]
        if np.any(np.abs(pa - pb) > CAMERA_TOLERANCE * np.abs(pb[:2]).max()):
            return f"the template's {camera} camera projection differs from the task's"
    if abs(template.baseline - task.baseline) > CAMERA_TOLERANCE * abs(task.baseline):
        return (
            f"the template's stereo baseline is {template.baseline * 1000:.1f} mm, "
            f"the task's {task.baseline * 1000:.1f} mm"
        )
    return ""


def _name(template: Template) -> str:
    return f"template {template.id or template.provenance.content_hash[:12]}"


def waypoints_in(task: Scene, camera: str) -> list[Waypoint]:
    """The task's waypoints in one camera's pixels, with the scene's pixel tolerance."""
    points = task.waypoints.get(camera, np.zeros((0, 2)))
    return [Waypoint(np.asarray(p, float), task.waypoint_tolerance_px) for p in points]


def obstacles_in(task: Scene, camera: str) -> list[Obstacle]:
    """The task's 3-D obstacles as discs in one camera's pixels (radius at the centre's depth)."""
    cal = _calibration(task.calibration, camera)
    out = []
    for x, y, z, r in task.obstacles_3d:
        centre = project(np.array([x, y, z]), cal)
        out.append(Obstacle(centre, float(cal.P[0, 0] * r / z)))
    return out


def _calibration(stereo: StereoCalibration, camera: str) -> Calibration:
    return stereo.camera(camera)


def _start(points: np.ndarray) -> np.ndarray | None:
    """The task's rest markers as the route start; a marker not seen at rest (NaN) is left to
    the warp (its warped template start)."""
    points = np.asarray(points, float)
    return None if np.isnan(points).all() else points


def _timing(template: Template, t_start: int) -> np.ndarray:
    return t_start + (template.stamps - template.stamps[0]).astype(np.int64)


def _single(task: Scene, score: TemplateScore, options: PlanOptions, t_start: int) -> TaskPlan:
    """The plan from one template, in image or world space."""
    template = score.template
    hand = hand_index(template.marker_names)
    try:
        if options.space == "world":
            return _world(task, score, options, t_start)
        plans, corrs = {}, {}
        constraints = _image_constraints(task)
        for camera in CAMERAS:
            corr = score.cameras[camera].correspondence
            plans[camera] = imitate(
                template.paths[camera],
                corr.template_points,
                corr.task_points,
                waypoints=constraints[camera][0],
                obstacles=constraints[camera][1],
                start=_start(task.start[camera]),
                **planner_options(options, hand),
            )
            corrs[camera] = corr
    except TpiError as exc:
        raise NoTemplateError(f"{_name(template)}: {exc}") from None
    paths = {c: plans[c].path for c in CAMERAS}
    timing = _timing(template, t_start)
    return _assemble(
        task, (template.id,), score, options, timing, paths, plans, corrs, constraints, hand=hand
    )


def _image_constraints(task: Scene) -> dict[str, tuple[list[Waypoint], list[Obstacle]]]:
    return {c: (waypoints_in(task, c), obstacles_in(task, c)) for c in CAMERAS}


def planner_options(options: PlanOptions, hand: int, *, world: bool = False) -> dict[str, Any]:
    """The ``imitate`` keyword arguments of ``options`` (the 3-D radius and grid when ``world``)
    with ``hand`` the marker IPA adjusts."""
    return {
        "marker": hand,
        "lam": options.lam,
        "radius": options.world_radius if world else options.radius,
        "grid": options.world_grid if world else options.grid,
        "route": options.route,
        "max_iterations": options.max_iterations,
    }


def _world(task: Scene, score: TemplateScore, options: PlanOptions, t_start: int) -> TaskPlan:
    """One 3-D warp of the triangulated template path, projected into both cameras."""
    template = score.template
    hand = hand_index(template.marker_names)
    corr = correspond_3d(template.scene, task, markers=template.marker_names)
    cal = task.calibration.left
    depth = np.asarray(task.waypoints_3d, float).reshape(-1, 3)[:, 2]
    waypoints = [
        Waypoint(p, task.waypoint_tolerance_px * z / cal.P[0, 0])
        for p, z in zip(np.asarray(task.waypoints_3d, float).reshape(-1, 3), depth, strict=True)
    ]
    obstacles = [Obstacle(o[:3], float(o[3])) for o in np.asarray(task.obstacles_3d, float)]
    plan = imitate(
        template.path_3d,
        corr.template_points,
        corr.task_points,
        waypoints=waypoints,
        obstacles=obstacles,
        start=_start(task.start_3d),
        **planner_options(options, hand, world=True),
    )
    cals = task.calibration.cameras
    paths = {c: project(plan.path, cals[c]) for c in CAMERAS}
    return _assemble(
        task,
        (template.id,),
        score,
        options,
        _timing(template, t_start),
        paths,
        {"world": plan},
        {"world": corr},
        {"world": (waypoints, obstacles)},
        hand=hand,
        path_3d=plan.path,
    )


def _fused(
    task: Scene, scores: Sequence[TemplateScore], options: PlanOptions, t_start: int
) -> TaskPlan:
    """One plan per camera from the K best templates, fused with their scores as weights."""
    weights = fusion_weights(scores)
    hand = hand_index(scores[0].template.marker_names)
    plans, corrs = {}, {}
    constraints = _image_constraints(task)
    for camera in CAMERAS:
        plans[camera] = imitate_fused(
            fused_items(scores, camera),
            waypoints=constraints[camera][0],
            weights=weights,
            obstacles=constraints[camera][1],
            start=_start(task.start[camera]),
            **STEREO_FUSION,
            **planner_options(options, hand),
        )
        corrs[camera] = scores[0].cameras[camera].correspondence
    w = np.asarray(weights) / np.sum(weights)
    duration = float(np.dot(w, [s.template.stamps[-1] - s.template.stamps[0] for s in scores]))
    steps = len(plans["left"].path)
    stamps = t_start + np.rint(np.linspace(0.0, duration, steps)).astype(np.int64)
    paths = {c: plans[c].path for c in CAMERAS}
    ids = tuple(s.template.id for s in scores)
    plan = _assemble(
        task, ids, scores[0], options, stamps, paths, plans, corrs, constraints, hand=hand
    )
    plan.evidence = weakest([plan.evidence, *(s.evidence for s in scores)])
    plan.confidence = min(plan.confidence, *(s.confidence for s in scores))
    return plan


def fused_items(scores: Sequence[TemplateScore], camera: str) -> list[tuple[Any, Any, Any]]:
    """``imitate_fused``'s items for one camera: each template's path and control point pairs."""
    return [
        (
            s.template.paths[camera],
            s.cameras[camera].correspondence.template_points,
            s.cameras[camera].correspondence.task_points,
        )
        for s in scores
    ]


def _assemble(
    task: Scene,
    ids: tuple[str, ...],
    score: TemplateScore,
    options: PlanOptions,
    stamps: np.ndarray,
    paths: dict[str, np.ndarray],
    plans: dict[str, Plan],
    corrs: dict[str, Correspondence],
    constraints: dict[str, tuple[list[Waypoint], list[Obstacle]]],
    *,
    hand: int,
    path_3d: np.ndarray | None = None,
) -> TaskPlan:
    """Triangulate (unless given), measure the epipolar disagreement, gather the warnings."""
    if path_3d is None:
        path_3d, _ = triangulate_path(
            paths["left"], paths["right"], task.calibration, grid=options.grid
        )
    epipolar = np.abs(paths["left"][..., 1] - paths["right"][..., 1])
    warnings = [f"{name}: {w}" for name, plan in plans.items() for w in plan.warnings]
    for name, plan in plans.items():
        for i in np.flatnonzero(~plan.waypoints_met):
            warnings.append(f"{name}: waypoint {i} missed after {plan.ipa_iterations} IPA steps")
        for i in np.flatnonzero(~plan.obstacles_clear):
            warnings.append(f"{name}: obstacle {i} not cleared")
    if not np.isfinite(path_3d).all():
        warnings.append(f"{int(np.isnan(path_3d[..., 0]).sum())} plan points do not triangulate")
    least = max(corrs.values(), key=lambda c: EVIDENCE.index(c.evidence))
    if least.evidence != "features":
        warnings.append(
            f"the plan rests on the {least.evidence} evidence (confidence "
            f"{least.confidence:.2f}), not on verified feature matches: {least.problem}"
        )
    return TaskPlan(
        template_ids=ids,
        score=score,
        space=options.space,
        marker_names=score.template.marker_names,
        hand=hand,
        stamps=np.asarray(stamps, np.int64),
        paths=paths,
        path_3d=path_3d,
        epipolar=epipolar,
        plans=plans,
        correspondences=corrs,
        options=options,
        calibration=task.calibration,
        constraints=constraints,
        warnings=warnings,
        evidence=least.evidence,
        confidence=least.confidence,
    )


def human_metrics(plan: TaskPlan, human: Any) -> dict[str, float]:
    """APD, MSD and R² of the plan's hand path against the human's, time-resampled and by arc
    length, per camera (px) and in 3-D (mm); keys as the evaluation's, e.g. ``r2_time_3d``."""
    hand, human_hand = plan.hand, hand_index(human.marker_names)
    pairs = {c: (plan.paths[c][:, hand], human.paths[c][:, human_hand]) for c in CAMERAS}
    pairs["3d"] = (plan.path_3d[:, hand] * 1000.0, human.path_3d[:, human_hand] * 1000.0)
    out: dict[str, float] = {}
    for space, (planned, recorded) in pairs.items():
        if not (np.isfinite(planned).all() and np.isfinite(recorded).all()):
            plan.warnings.append(f"no {space} metrics: the plan or the human path has gaps")
            continue
        values = keyed_metrics(space, [planned], [recorded])
        out.update({key: float(column[0]) for key, column in values.items()})
    return out


def finite_max(values: np.ndarray) -> float | None:
    """The largest finite value, ``None`` when there is none."""
    finite = np.asarray(values)[np.isfinite(values)]
    return float(finite.max()) if finite.size else None
