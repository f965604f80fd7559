"""Template fusion: warp several templates to the task, average them on one time base, then plan.

This is the paper's "weighted approach towards template selection" (VII): each template is warped
to the task by its own control points, the warped paths are aligned and averaged with normalised
weights on their weighted-mean number of steps, and the average is planned as a template already
in task space (identity control points), so the cloud, the minimum-energy route and the plan
adjustment still meet the task's waypoints.

Alignment (``align``): ``"time"`` averages the points at equal normalised times;
``"arc"`` averages the points where the paths reach the same fraction of their length, at
the weighted-mean time of that fraction, so the fused shape is not blurred by paths that are
faster in one part and slower in another while the fused timing is the mean timing; ``"dtw"``
time-warps each path onto the time alignment's mean and averages the points matched to each of
its steps, a few rounds (DTW barycentre averaging), which matches features the templates reach at
different times. Weighting:
``bending=True`` multiplies each given weight by exp(-E / median E), E the bending energy of the
template's warp (``Warp.bending_energy``), so the templates whose scene must be bent least to fit
the task count most; the rule is scale-free.

Measured (README, "Recorded demonstrations"; mean MSD relative to ProMP on the recorded sets of
``../shared/realdemos``, arc-length basis): arc-length alignment with bending weights takes
3D_Cshape_bottom from 0.87 to 0.63, 3D_viapoint_3 from 1.08 to 0.97 and lasa_BendedLine from 2.56
to 1.14. On the sample world's fused study (``tpi-logs evaluate --fuse 3``, 75 tasks, per-camera
fusion weighted by template score) the same options are worse: mean left-camera MSD 50.5 → 71.8
px² (time basis), 42.5 → 46.8 px² (arc), and 3-D 490 → 5738 mm², where the two cameras' fused
paths get different timings and weights and no longer triangulate point for point; those
weights stay an option.
``align="dtw"`` with ``conditioned=True`` (the defaults; full protocol, fused/ProMP arc basis):
worst set 1.02 → 0.84 (3D_viapoint_3 1.02 → 0.69, lasa_BendedLine 0.93 → 0.84), worse on 2 sets
by 0.01; time basis 3D_Cshape_bottom 0.91 → 1.01. On the sample world's per-camera fused cells
(``--fuse 3``) DTW took the mean MSD left from 32.7 to 33.4 px² (time basis) and 3-D from 362
to 410 mm², so ``tpi-logs plan`` and ``evaluate`` fuse with ``STEREO_FUSION``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from tpi_logs.choices import (
    ALIGNS,
    DISPLACEMENTS,
    Align,
    Displacement,
    Kernel,
    Refine,
    Route,
    check,
)
from tpi_logs.errors import InvalidArgumentError
from tpi_logs.imitation.adjust import as_waypoints
from tpi_logs.imitation.correspond import distinct_pairs
from tpi_logs.imitation.displacement import blend_correction, rigid_beyond_start, scaled_correction
from tpi_logs.imitation.warp import fit_warp
from tpi_logs.resample import resample

if TYPE_CHECKING:
    from tpi_logs.choices import Adjust
    from tpi_logs.imitation.adjust import Obstacle, Waypoint
    from tpi_logs.imitation.result import Plan


def normalised_weights(weights: Sequence[float] | np.ndarray | None, count: int) -> np.ndarray:
    """``weights`` scaled to sum 1 (equal when None); they must be finite, >= 0, not all 0."""
    if count == 0:
        raise InvalidArgumentError("fusion needs at least one template")
    w = np.ones(count) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if len(w) != count:
        raise InvalidArgumentError(f"fusion: {len(w)} weights given for {count} templates")
    if not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise InvalidArgumentError(
            f"fusion: weights must be finite, >= 0 and not all 0, got {w.tolist()}"
        )
    return w / w.sum()


def progress(path: np.ndarray) -> np.ndarray:
    """Fraction (p,) of ``path``'s (p, ...) length covered at each step, 0 to 1 (time if still)."""
    flat = np.asarray(path, dtype=np.float64).reshape(len(path), -1)
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(flat, axis=0), axis=1))])
    if len(flat) < 2 or length[-1] <= 0:
        return np.linspace(0.0, 1.0, len(flat))
    return length / length[-1]


def fuse_paths(
    paths: Sequence[np.ndarray],
    weights: Sequence[float] | None = None,
    *,
    align: Align = "time",
) -> np.ndarray:
    """Weighted mean of ``paths`` (each (p_i, ...)) on the weighted-mean number of steps S.

    ``align="time"``: each path resampled at S equal normalised times (``resample``).
    ``align="arc"``: the fused progress ū(t) = Σ w_k u_k(t) (u_k = ``progress`` of path k
    over normalised time) is the mean timing; path k contributes its point at the time it reaches
    progress ū(t) (inverting u_k linearly, then the time spline of ``resample``).
    ``align="dtw"``: DTW barycentre averaging from the time alignment's mean μ: each path is
    time-warped onto μ (``kernels.dtw_means``, within ``DTW_BAND`` of the diagonal), μ's step l
    takes the weighted mean of the points matched to it, ``DTW_ITERATIONS`` times; the ends stay
    the time alignment's. Identical paths fuse to themselves exactly under all three.
    """
    w = normalised_weights(weights, len(paths))
    return np.einsum("k,k...->...", w, aligned_paths(paths, w, align=align))


DTW_BAND = 0.1  # the warping's band: this share of the S steps either side of the diagonal
DTW_ITERATIONS = 5  # rounds of warping onto the mean and averaging


def aligned_paths(
    paths: Sequence[np.ndarray], weights: np.ndarray, *, align: Align = "time"
) -> np.ndarray:
    """The paths side by side as ``fuse_paths`` averages them: (K, S, ...), ``weights`` (K,)
    normalised."""
    check("align", align, ALIGNS)
    w = np.asarray(weights, dtype=np.float64)
    steps = max(2, round(float(np.dot(w, [len(p) for p in paths]))))
    paths = [np.asarray(p, dtype=np.float64) for p in paths]
    if align == "time":
        return np.stack([resample(p, steps) for p in paths])
    if align == "dtw":
        return _dtw_aligned(np.stack([resample(p, steps) for p in paths]), w)
    t = np.linspace(0.0, 1.0, steps)
    times = [np.linspace(0.0, 1.0, len(p)) for p in paths]
    fractions = [progress(p) for p in paths]
    mean = np.dot(w, [np.interp(t, tk, uk) for tk, uk in zip(times, fractions, strict=True)])
    from scipy.interpolate import CubicSpline  # lazily: scipy.interpolate takes ~0.3 s to import

    out = np.zeros((len(paths), steps, *paths[0].shape[1:]))
    for n, (path, tk, uk) in enumerate(zip(paths, times, fractions, strict=True)):
        if len(path) == 1:
            out[n] = path[0]
            continue
        rising = np.concatenate([[True], np.diff(uk) > 0])  # still steps do not advance
        when = np.interp(mean, uk[rising], tk[rising])
        out[n] = CubicSpline(tk, path, axis=0)(when)
    return out


def _dtw_aligned(timed: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``aligned_paths``' DTW alignment of the time-aligned paths ``timed`` (K, S, ...)."""
    from tpi_logs.compiled import ready
    from tpi_logs.imitation import kernels

    K, S = timed.shape[:2]
    flat = np.ascontiguousarray(timed.reshape(K, S, -1))
    # the Python twin takes seconds for a few long paths: wait for the compiled kernel
    warp = kernels.dtw_means if ready(wait=True) else kernels.python_twin().dtw_means
    band = max(1.0, DTW_BAND * S)
    out = flat.copy()
    for _ in range(DTW_ITERATIONS):
        mean = np.ascontiguousarray(np.einsum("k,kij->ij", w, out))
        for k in range(K):
            warp(mean, flat[k], band, out[k])
        out[:, 0], out[:, -1] = flat[:, 0], flat[:, -1]
    return out.reshape(timed.shape)


STEREO_FUSION: dict = {"align": "time", "conditioned": False}
"""``imitate_fused``'s options for per-camera plans that are triangulated together (``tpi-logs
plan`` and ``evaluate``): each camera's fusion keeps the templates' common normalised timing
and is not conditioned on its own image of a waypoint, so the two cameras' fused paths still
correspond point for point (README, "Recorded demonstrations": DTW alignment and conditioning
each made the sample world's fused 3-D paths worse)."""

SHRINK = 1.0  # conditioning noise: this share of the templates' variance at the waypoint


def condition(
    aligned: np.ndarray,
    weights: np.ndarray,
    waypoints: Sequence[Waypoint],
    marker: int = -1,
) -> np.ndarray:
    """The fused path conditioned on the waypoints by the templates' spread, (S, ...).

    ``aligned`` (K, S, ...) are the aligned warped templates (``aligned_paths``), μ their
    weighted mean and Δ_k = Y_k - μ. Each waypoint b is tied to the step l_b of μ's ``marker``
    nearest to it; with D_k = (Δ_k at those steps and that marker, stacked), the templates'
    weighted covariance Σ = Σ_k w_k Δ_k D_kᵀ and A = Σ_k w_k D_k D_kᵀ, the result is the
    Gaussian conditional mean μ + Σ (A + σ² I)⁻¹ (b - μ_l): the whole path moves the way the
    templates vary together with the point at l_b (where they all agree, e.g. at control points,
    it does not move). The observation noise σ² of a waypoint is ``SHRINK`` times the templates'
    mean variance per coordinate there (at least its tolerance²): trusting the waypoint as much
    as the templates' mean, it moves that point about half-way, which keeps the few templates'
    rank-deficient covariance from bending the path into their exact span. IPA then fixes what
    is left. Measured on 3D_viapoint_3 (README, "Recorded demonstrations").
    """
    Y = np.asarray(aligned, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    mean = np.einsum("k,k...->...", w, Y)
    if not waypoints:
        return mean
    K, S = Y.shape[:2]
    hand = mean.reshape(S, -1, mean.shape[-1])[:, marker]
    steps = [int(np.argmin(np.linalg.norm(hand - b.position, axis=1))) for b in waypoints]
    dev = (Y - mean).reshape(K, S, -1, mean.shape[-1])
    D = np.concatenate([dev[:, s, marker] for s in steps], axis=1)  # (K, n·d)
    miss = np.concatenate([b.position - hand[s] for b, s in zip(waypoints, steps, strict=True)])
    A = np.einsum("k,ki,kj->ij", w, D, D)
    d = mean.shape[-1]
    spread = np.diag(A).reshape(len(waypoints), d).mean(1)  # templates' variance per waypoint
    noise = np.repeat(
        [max(SHRINK * v, b.tolerance**2) for b, v in zip(waypoints, spread, strict=True)], d
    )
    A = A + np.diag(noise)
    gain = np.linalg.pinv(A) @ miss  # A is singular where the templates agree and σ = 0
    shift = np.einsum("k,k...,k->...", w, dev, D @ gain)
    return mean + shift.reshape(mean.shape)


def bending_weights(weights: np.ndarray, energy: Sequence[float]) -> np.ndarray:
    """``weights`` × exp(-E / median E), renormalised (unchanged when the median E is 0)."""
    e = np.asarray(energy, dtype=np.float64)
    ref = float(np.median(e))
    if not ref > 0:
        return weights
    return normalised_weights(weights * np.exp(-e / ref), len(e))


def warped_path(
    template_path: np.ndarray,
    template_points: np.ndarray,
    task_points: np.ndarray,
    lam: float = 0.0,
    *,
    kernel: Kernel = "thin_plate_spline",
) -> tuple[np.ndarray, tuple[str, ...]]:
    """The template path mapped into the task by the thin-plate spline of its control points."""
    warp = fit_warp(template_points, task_points, lam=lam, kernel=kernel)
    return warp.apply(template_path), warp.warnings


def task_anchors(task_points: Sequence[np.ndarray], tol: float) -> np.ndarray:
    """All templates' task control points, first template's first (its start), without twins.

    These are held fixed when the fused path is planned (the identity warp of the fused path).
    """
    points = np.concatenate([np.asarray(p, dtype=np.float64) for p in task_points])
    return points[distinct_pairs(points, points, tol)]


def imitate_fused(
    templates: Sequence[tuple[np.ndarray, ...]],
    task_points: np.ndarray | None = None,
    *,
    waypoints: Sequence[Waypoint] | np.ndarray | None = None,
    obstacles: Sequence[Obstacle] | np.ndarray | None = None,
    waypoint_tolerance: float | None = None,
    weights: Sequence[float] | None = None,
    align: Align = "dtw",
    bending: bool = False,
    conditioned: bool = True,
    lam: float = 0.0,
    kernel: Kernel = "thin_plate_spline",
    displacement: Displacement = "blend",
    adjust: Adjust = "pair",
    radius: float = 2.0,
    grid: float = 1.0,
    route: Route = "dp",
    refine: Refine = "taut",
    max_iterations: int = 10,
    start: np.ndarray | None = None,
    marker: int = -1,
) -> Plan:
    """One plan from several templates: ``(template_path, template_points)`` pairs sharing the
    ``task_points``, or ``(template_path, template_points, task_points)`` triples of their own.

    Each path is warped to the task by its own thin-plate spline (``lam``, ``kernel``,
    ``displacement`` as in ``imitate``, but by default ``"blend"``: on the recorded sets the
    size law of ``"scaled"``/``"auto"`` takes the fused plan on 3D_Cshape_bottom from 0.80 to
    0.86 of ProMP's MSD, README "Recorded demonstrations"), the
    warped paths are fused (``fuse_paths`` with ``align``, default ``"dtw"``; ``weights``,
    default equal, times ``bending_weights`` when ``bending``; with ``conditioned``, the
    default, the fused path is first conditioned on the waypoints by the templates' spread,
    ``condition``; per-camera plans that are triangulated together take ``STEREO_FUSION``
    instead) and the fusion is
    planned by the
    core's ``imitate`` as a template already in task space: identity control points at every task
    control point, so the cloud, the route and the plan adjustment run on the fused path and
    ``waypoints`` and ``obstacles`` are met as in a single plan. The other keyword arguments are
    ``imitate``'s. The weights and the per-template warp warnings are recorded in the plan's
    ``warnings`` (after ``bending_weights``).
    """
    # the core planner lands beside this module; imported here so the fusion helpers stand alone
    from tpi_logs.imitation.plan import imitate

    check("displacement", displacement, DISPLACEMENTS)
    items = [_unpack(t, task_points, n) for n, t in enumerate(templates)]
    w = normalised_weights(weights, len(items))
    warped, notes, energy = [], [], []
    for n, (path, source, target) in enumerate(items):
        warp = fit_warp(source, target, lam=lam, kernel=kernel)
        mapped = warp.apply(path)
        model = displacement
        if model == "auto":
            model = "scaled" if rigid_beyond_start(path, source, target) else "blend"
        if model == "blend":
            mapped = mapped + np.swapaxes(
                blend_correction(np.swapaxes(path, 0, -2), np.swapaxes(mapped, 0, -2)), 0, -2
            )
        elif model == "scaled":
            one = path.ndim == 2
            three = path[:, None] if one else path
            shift = scaled_correction(three, source, target, lam, kernel)
            mapped = mapped + (shift[:, 0] if one else shift)
        warped.append(mapped)
        energy.append(warp.bending_energy)
        notes.extend(f"template {n}: {note}" for note in warp.warnings)
    if bending:
        w = bending_weights(w, energy)
    if conditioned:
        d = warped[0].shape[-1]
        fused = condition(
            aligned_paths(warped, w, align=align),
            w,
            as_waypoints(waypoints, d, waypoint_tolerance),
            marker,
        )
    else:
        fused = fuse_paths(warped, w, align=align)
    anchors = task_anchors([target for _, _, target in items], tol=1e-9 * _extent(fused))
    plan = imitate(
        fused,
        anchors,
        anchors,
        waypoints=waypoints,
        obstacles=obstacles,
        waypoint_tolerance=waypoint_tolerance,
        lam=lam,
        kernel=kernel,
        displacement="blend",  # the identity warp: no correction, as in every earlier plan
        adjust=adjust,
        radius=radius,
        grid=grid,
        route=route,
        refine=refine,
        max_iterations=max_iterations,
        start=start,
        marker=marker,
    )
    summary = f"fused {len(items)} templates, weights " + " ".join(f"{x:.3f}" for x in w)
    return replace(plan, warnings=(summary, *notes, *plan.warnings))


def _unpack(item: tuple[np.ndarray, ...], task_points: np.ndarray | None, n: int):
    """(path, template points, task points) of one template entry, checked for shape."""
    if len(item) == 3:
        path, source, target = item
    elif len(item) == 2 and task_points is not None:
        path, source = item
        target = task_points
    else:
        raise InvalidArgumentError(
            f"fusion: template {n} must be (path, template_points) with task_points given, "
            "or (path, template_points, task_points)"
        )
    source, target = np.asarray(source, dtype=np.float64), np.asarray(target, dtype=np.float64)
    if source.shape != target.shape:
        raise InvalidArgumentError(
            f"fusion: template {n} has {source.shape} template and {target.shape} task points"
        )
    return np.asarray(path, dtype=np.float64), source, target


def _extent(path: np.ndarray) -> float:
    """Size of a path's bounding box, at least 1 (a tolerance scale)."""
    flat = path.reshape(len(path), -1)
    return max(1.0, float(np.ptp(flat, axis=0).max()))
