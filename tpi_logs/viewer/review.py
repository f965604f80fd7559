"""``plan --rerun`` / ``--save-rrd``: the planned log replayed with each plan's construction.

The plan is drawn on the raw camera frames (route, mapped path, each step's cloud, control
points) and in its own rectified ``plan/<camera>`` spaces, with the route after each IPA re-warp
(as the planner recorded it) as ``ipa/<iteration>``; the output log's Foxglove overlays are left
out, as they would draw the same plan a second time.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from tpi_logs.imitation.correspond import WORLD
from tpi_logs.planning.messages import ROOT, step_clouds
from tpi_logs.planning.run import PlanRun
from tpi_logs.planning.task import TaskPlan
from tpi_logs.template import CAMERAS, Calibration
from tpi_logs.viewer.layout import FACTS, blueprint, log_legend
from tpi_logs.viewer.plan import log_plan, log_plan_on_image, plan_root
from tpi_logs.viewer.scene import log_scene_log
from tpi_logs.vision.stereo import project


def ipa_steps(plan: TaskPlan, name: str) -> list[np.ndarray]:
    """The routes of the plan ``name`` (a camera or ``world``) after 0, 1, … IPA re-warps, as the
    planner recorded them (``Plan.routes``); empty when IPA did not iterate."""
    made = plan.plans[name]
    return list(made.routes) if made.ipa_iterations else []


def _calibration(plan: TaskPlan, camera: str) -> Calibration:
    return plan.calibration.camera(camera)


def _metrics_of(plan: TaskPlan, name: str) -> dict[str, float]:
    """The human-path metrics of one plan space: ``apd_time_left`` for left, ``…_3d`` for world."""
    suffix = "_3d" if name == WORLD else f"_{name}"
    return {k: v for k, v in plan.metrics.items() if k.endswith(suffix)}


def log_world_plan_on_images(
    rec: rr.RecordingStream, plan: TaskPlan, history: list[np.ndarray]
) -> None:
    """A 3-D plan projected onto both cameras' raw frames."""
    made = plan.plans[WORLD]
    for camera in CAMERAS:
        cal = _calibration(plan, camera)
        log_plan_on_image(
            rec,
            camera,
            cal,
            stamps=plan.stamps,
            route=plan.paths[camera],
            mapped=project(made.mapped, cal),
            clouds=step_clouds(plan, camera, cal),
            control_points=project(made.control_target, cal),
            names=plan.marker_names,
            iterations=[project(route, cal) for route in history],
        )


def plan_builder(run: PlanRun) -> Callable[[rr.RecordingStream], rrb.Blueprint]:
    """A viewer builder: the output log, then template, warp, clouds, route, IPA per plan space."""

    def build(rec: rr.RecordingStream) -> rrb.Blueprint:
        log_legend(rec)
        scene = log_scene_log(rec, run.out_path, skip={f"{ROOT}/{c}/annotations" for c in CAMERAS})
        plan = run.plan
        single = len(plan.template_ids) == 1
        template = plan.score.template
        spaces, facts = [], list(scene.facts)
        for name, made in plan.plans.items():
            camera = None if name == WORLD else name
            source = template.path_3d if camera is None else template.paths[camera]
            waypoints, obstacles = plan.constraints[name]
            history = ipa_steps(plan, name)
            log_plan(
                rec,
                made,
                camera=camera,
                stamps=plan.stamps,
                template_path=source if single else None,
                names=plan.marker_names,
                waypoints=waypoints,
                obstacles=obstacles,
                iterations=history,
                metrics=_metrics_of(plan, name),
                calibration=None if camera is None else _calibration(plan, camera),
            )
            facts.append(f"{FACTS}/{camera or WORLD}")
            if camera is None:
                log_world_plan_on_images(rec, plan, history)
            else:
                spaces.append(plan_root(camera))
        return blueprint(
            cameras=[c for c in CAMERAS if scene.frames.get(c)] or CAMERAS,
            plan_spaces=spaces,
            facts=facts,
            image_sizes=scene.sizes,
        )

    return build
