"""``plan --rerun`` / ``--save-rrd``: the planned log replayed with each plan's construction."""

from __future__ import annotations

from collections.abc import Callable

import rerun as rr
import rerun.blueprint as rrb

from tpi_logs.planning.run import PlanRun
from tpi_logs.template import CAMERAS
from tpi_logs.viewer.layout import blueprint
from tpi_logs.viewer.plan import log_plan, plan_root
from tpi_logs.viewer.scene import log_scene_log


def plan_builder(run: PlanRun) -> Callable[[rr.RecordingStream], rrb.Blueprint]:
    """A viewer builder: the output log, then template, warp, clouds, route per plan space."""

    def build(rec: rr.RecordingStream) -> rrb.Blueprint:
        log_scene_log(rec, run.out_path)
        plan = run.plan
        single = len(plan.template_ids) == 1
        template = plan.score.template
        spaces = []
        for name, made in plan.plans.items():
            camera = None if name == "world" else name
            source = template.path_3d if camera is None else template.paths[camera]
            waypoints, obstacles = plan.constraints[name]
            log_plan(
                rec,
                made,
                camera=camera,
                stamps=plan.stamps,
                template_path=source if single else None,
                names=plan.marker_names,
                waypoints=waypoints,
                obstacles=obstacles,
                metrics={k: v for k, v in plan.metrics.items() if k.startswith(name)},
            )
            if camera is not None:
                spaces.append(plan_root(camera))
        return blueprint(cameras=CAMERAS, plan_spaces=spaces)

    return build
