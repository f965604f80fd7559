"""``imitate``: warp the template path into the task, route it through the clouds, adjust it.

Shapes: a template path is (p, d) for one tracked point or (p, m, d) for m markers (d = 2 image
pixels, d = 3 world metres); control points are (k, d), the template's P_i and the task's P_o
(paper, IV-A), conventionally with the start pair first. Every marker is warped by the same warp
and routed independently (the paper's "each point-of-interest independently"). The route of each
marker starts exactly at ``start`` (default: the warped first path point, which is the task start
when the start pair is among the control points and λ = 0; a marker whose ``start`` row is NaN,
e.g. one hidden at rest, takes that default). Waypoints and obstacles act on one
marker, ``marker`` (default -1, the hand).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tpi_logs.choices import (
    Adjust,
    Displacement,
    Kernel,
    Refine,
    Route,
)
from tpi_logs.imitation import batch, quick
from tpi_logs.imitation.adjust import (
    Obstacle,
    Waypoint,
)
from tpi_logs.imitation.result import Plan


def imitate(
    template_path: np.ndarray,
    template_points: np.ndarray,
    task_points: np.ndarray,
    *,
    waypoints: Sequence[Waypoint] | np.ndarray | None = None,
    obstacles: Sequence[Obstacle] | np.ndarray | None = None,
    waypoint_tolerance: float | None = None,
    lam: float = 0.0,
    kernel: Kernel = "thin_plate_spline",
    displacement: Displacement = "auto",
    adjust: Adjust = "pair",
    radius: float = 2.0,
    grid: float = 1.0,
    route: Route = "dp",
    refine: Refine = "taut",
    max_iterations: int = 10,
    start: np.ndarray | None = None,
    marker: int = -1,
) -> Plan:
    """Plan the task path by imitating ``template_path`` (see the module docstring).

    Parameters
    ----------
    template_path : array_like, shape (p, d) or (p, m, d)
        The demonstrated path (d = 2 image pixels or d = 3 world units).
    template_points, task_points : array_like, shape (k, d)
        Control points P_i of the template and their positions P_o in the task.
    waypoints : sequence of Waypoint, or array_like of shape (n, d), optional
        Points the route of ``marker`` must pass; array rows share ``waypoint_tolerance``
        (default ``Waypoint.tolerance``).
    obstacles : sequence of Obstacle, or array_like of shape (n, d + 1), optional
        Discs/spheres to stay out of; array rows are centre and radius (margin 0).
    lam : float
        Thin-plate regulariser λ >= 0 (0 interpolates the control points).
    kernel : {"thin_plate_spline", "linear"}
        Radial kernel of the warp, r² log r or -r (``warp`` module).
    displacement : {"auto", "blend", "warp", "scaled"}
        "blend" keeps the warp near the template's start-goal segment and farther out blends the
        start's and goal's displacements along the path (``displacement.blend_correction``,
        computed once from the task's own control points; IPA's control pairs and shifts act on
        top of it); "warp" moves every path point by the warp (the paper); "scaled" is "blend"
        on the template first scaled about its goal by the square root of the change of the
        start-goal distance that the warp does not explain (``displacement.scaled_correction``;
        the shape grows with the reach, as recorded handwriting does); "auto" (default) is
        "scaled" where the control points other than the start are the template's moved as one
        rigid body and the start is not (``displacement.rigid_beyond_start``: a start and one
        object of known geometry, which say nothing of how the space between them stretches;
        with waypoints the template is cut at them and each piece moved from its ends,
        ``displacement.anchored_correction``) and "blend" everywhere else (features found in a
        scene whose objects moved apart; a scene whose objects all stayed while the start moved
        counts as rigid). Chosen by measurement (README, "Recorded demonstrations"): "blend" is
        closer to the human than "warp" on the recorded sets (worst ratio to DMP 3.01 → 1.05)
        and on the sample world's study (3-D mean MSD 14 965 → 9 374 mm², left 5 313 → 5 300
        px²); on the recorded sets, whose tasks are a start and a rigid object, "auto" is closer
        still (8 of the 12 sets within 0.85 of DMP's MSD against 7, all 12 at most DMP's on the
        time basis against 9), while "scaled" is worse on the sample world's feature-matched
        cells, which "auto" plans as "blend" does.
    adjust : {"spread", "pair", "neighbourhood"}
        How Iterative Plan Adjustment fixes an unmet constraint (``adjust`` module): "pair" is
        the paper's step, a new control pair (that step's template point → the target) for the
        warp; "neighbourhood" adds that pair and two more, at the steps 3% of the path before
        and after it, moved by the same offset (``batch.NEIGHBOUR_SPACING``); "spread" adds to
        the warped path the smooth displacement ``spread_shift`` that takes the chosen route
        step onto its target.
    radius, grid : float
        Candidate cloud radius ρ and lattice step, in path units.
    route : {"dp", "single"}
        Exact dynamic programme or the paper's single-pass rule.
    refine : {"taut", "lattice"}
        "taut" (default) moves each of the route's grid points within its cell (±``grid``/2 per
        axis) to the taut string through those cells, the points that minimise the route
        energy there (``route.taut``): the same cells without the lattice's staircase, each
        marker's end at its cell's point nearest the goal, each step IPA fixed at its cell's
        point nearest the target. Constraints are checked on the reported path, ``cost`` is its
        energy and ``Plan.lattice`` keeps the grid points. "lattice" reports the grid points
        (the paper). Chosen by measurement (README, "Recorded demonstrations"): worst ratio to
        DMP on the recorded sets 1.05 → 1.00, to ProMP 1.08 → 1.02; sample world's 3-D mean
        MSD 9 374 → 8 958 mm² on the cells triangulated both ways.
    max_iterations : int
        Cap on IPA re-warps.
    start : array_like, shape (d,) or (m, d), optional
        Where each marker's route starts (default: its warped first point).
    marker : int
        The marker the constraints act on.

    Raises
    ------
    InvalidArgumentError
        A wrong shape, NaN or value, naming the argument.
    """
    if waypoints is None and obstacles is None and waypoint_tolerance is None:
        plan = quick.quick_plan(
            template_path, template_points, task_points, start, lam, kernel, displacement,
            adjust, radius, grid, route, refine, max_iterations, marker,
        )  # fmt: skip
        if plan is not None:
            return plan
    return batch.plan_batch(
        [template_path],
        [template_points],
        [task_points],
        waypoints=[waypoints],
        obstacles=[obstacles],
        starts=[start],
        waypoint_tolerance=waypoint_tolerance,
        lam=lam,
        kernel=kernel,
        displacement=displacement,
        adjust=adjust,
        radius=radius,
        grid=grid,
        route=route,
        refine=refine,
        max_iterations=max_iterations,
        marker=marker,
    )[0]


def imitate_batch(
    template_paths: Sequence[np.ndarray],
    template_points: Sequence[np.ndarray],
    task_points: Sequence[np.ndarray],
    *,
    waypoints: Sequence[Sequence[Waypoint] | np.ndarray | None] | None = None,
    obstacles: Sequence[Sequence[Obstacle] | np.ndarray | None] | None = None,
    starts: Sequence[np.ndarray | None] | None = None,
    waypoint_tolerance: float | None = None,
    lam: float = 0.0,
    kernel: Kernel = "thin_plate_spline",
    displacement: Displacement = "auto",
    adjust: Adjust = "pair",
    radius: float = 2.0,
    grid: float = 1.0,
    route: Route = "dp",
    refine: Refine = "taut",
    max_iterations: int = 10,
    marker: int = -1,
) -> list[Plan]:
    """``imitate`` for B problems at once; equal to looping ``imitate``, much faster.

    Item b is ``template_paths[b]`` ((p_b, d) or (p_b, m, d); p_b and k_b may vary, m and d
    not), ``template_points[b]``/``task_points[b]`` ((k_b, d)) and, optionally,
    ``waypoints[b]``, ``obstacles[b]``, ``starts[b]`` (None for none/default). Warps are fitted,
    applied and routed as one padded batch; IPA re-runs only the items that need it.
    """
    options = dict(
        lam=lam,
        kernel=kernel,
        displacement=displacement,
        adjust=adjust,
        radius=radius,
        grid=grid,
        route=route,
        refine=refine,
        max_iterations=max_iterations,
        marker=marker,
    )
    if waypoints is None and obstacles is None and starts is None and waypoint_tolerance is None:
        plans = quick.quick_batch(template_paths, template_points, task_points, options)
        if plans is not None:
            return plans
    return batch.plan_batch(
        template_paths,
        template_points,
        task_points,
        waypoints=waypoints,
        obstacles=obstacles,
        starts=starts,
        waypoint_tolerance=waypoint_tolerance,
        **options,
    )
