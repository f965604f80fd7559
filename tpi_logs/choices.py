"""Every choice of tpi-logs as one ``Literal`` type, its values and the check of an argument.

The library, the command line and the report take these spellings and no others: a ``Literal``
for the type checker, the tuple of its values for messages and option help, and ``check`` for
the value at run time (an ``InvalidArgumentError`` naming the argument).
"""

from __future__ import annotations

from typing import Literal, TypeVar, get_args

from tpi_logs.errors import InvalidArgumentError

Route = Literal["dp", "single-pass"]
"""How the route through the candidate clouds is found: the exact dynamic programme, or the
paper's single-pass rule (eq 10)."""
ROUTES: tuple[Route, ...] = get_args(Route)

Space = Literal["image", "world"]
"""Where planning warps the template path: per camera image, or the triangulated 3-D points."""
SPACES: tuple[Space, ...] = get_args(Space)

Basis = Literal["time", "arc"]
"""How two paths are put side by side (compared by the metrics, averaged by fusion): at equal
normalised times, or at equal fractions of their length."""
BASES: tuple[Basis, ...] = get_args(Basis)

MarkerSource = Literal["auto", "images", "tracker"]
"""Where ingest takes the marker paths from: a tracker topic when present, the images, or the
tracker topic only."""
MARKER_SOURCES: tuple[MarkerSource, ...] = get_args(MarkerSource)

MetricSpace = Literal["left", "right", "3d"]
"""Where the study compares a plan with the human path: either camera (px) or 3-D (mm)."""
METRIC_SPACES: tuple[MetricSpace, ...] = get_args(MetricSpace)

Metric = Literal["apd", "msd", "r2"]
"""The paper's path metrics (eqs 12-14)."""
METRICS: tuple[Metric, ...] = get_args(Metric)

Method = Literal["tpi", "fused", "dmp"]
"""How a cell of the study was planned: one template, fused templates, or the DMP baseline."""
METHODS: tuple[Method, ...] = get_args(Method)

Kernel = Literal["thin_plate_spline", "linear"]
"""The warp's radial kernel φ (scipy ``RBFInterpolator``'s names): r² log r, or -r."""
KERNELS: tuple[Kernel, ...] = get_args(Kernel)

Adjust = Literal["spread", "pair", "neighbourhood"]
"""How Iterative Plan Adjustment fixes an unmet constraint: a smooth displacement of the warped
path, the paper's new control pair for the warp, or that pair and two more beside it carrying the
same offset."""
ADJUSTS: tuple[Adjust, ...] = get_args(Adjust)

Displacement = Literal["warp", "blend", "scaled", "auto"]
"""How the template path is moved into the task: by the warp everywhere; by the warp near the
template's start-goal segment and, beyond it, by the start's and goal's displacements blended
along the path's arc length (``displacement.blend_correction``); as "blend" with the template's
shape first scaled about its goal by the task's change of the start-goal distance
(``displacement.scaled_correction``); or "scaled" where the control points beyond the start
moved as one rigid body without the start (``displacement.rigid_beyond_start``; with waypoints,
anchored at them: ``displacement.anchored_correction``) and "blend" elsewhere."""
DISPLACEMENTS: tuple[Displacement, ...] = get_args(Displacement)

Align = Literal["time", "arc", "dtw"]
"""How fusion puts the warped templates side by side before averaging them: at equal normalised
times, at equal fractions of their length, or by dynamic time warping onto their mean."""
ALIGNS: tuple[Align, ...] = get_args(Align)

Refine = Literal["lattice", "taut"]
"""What the plan reports of its route: the route's grid points (the paper), or the taut string
through the cells they stand for (``route.taut``)."""
REFINES: tuple[Refine, ...] = get_args(Refine)

T = TypeVar("T", bound=str)


def check(name: str, value: str, choices: tuple[T, ...]) -> T:
    """``value`` if it is one of ``choices``, else an ``InvalidArgumentError`` naming ``name``."""
    if value not in choices:
        raise InvalidArgumentError(
            f"{name} must be one of {', '.join(choices)}; got {value!r}", argument=name
        )
    return value  # type: ignore[return-value]
