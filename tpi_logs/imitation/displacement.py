"""The displacement models of ``imitate(displacement=...)``: what is added to the template path
warped by the spline (``tpi_logs.imitation.warp``), each from the template path and the control
points alone.

- ``blend_correction`` ("blend"): the start's and the goal's displacements blended along the
  path, gated by its distance from the start-goal segment;
- ``scaled_correction`` ("scaled"): as "blend" with the template's shape scaled by the change in
  start-goal distance the warp does not explain (the size law; ``straight_width`` narrows the
  gate of nearly straight templates);
- ``anchored_correction``: "scaled" piece by piece between the start, the waypoints and the goal;
- ``rigid_beyond_start`` (and ``rigid_beyond_start_batch``): the test by which "auto" takes
  "scaled" (anchored where there are waypoints) rather than "blend".
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np

from tpi_logs.choices import Kernel
from tpi_logs.imitation.warp import fit_warp

BLEND_WIDTH = 1.0  # gate width c: distance from the start-goal segment, in segment lengths
BLEND_RATE = 6.0  # ω of the start displacement's decay (1 + ω u) e^(-ω u) over arc fraction u


def spring(u: np.ndarray | float, rate: float) -> np.ndarray | float:
    """A critically damped spring's decay (1 + r u) e^(-r u) at ``u`` (array_like or float):
    1 at u = 0, falling with rate r; every displacement model here shares it."""
    return (1.0 + rate * u) * np.exp(-rate * u)


def blend_correction(
    path: np.ndarray, mapped: np.ndarray, width: float = BLEND_WIDTH
) -> np.ndarray:
    """What to add to the warped path ``mapped`` for the ``"blend"`` displacement, (..., p, d).

    ``path`` (..., p, d) is the template path, ``mapped`` its image under the warp. With
    D(x) = f(x) - x the warp's displacement, u the arc-length fraction of the template path at
    each step (``fuse.progress``) and s, g its first and last points, the blended displacement is

        D_b(u) = D(g) + (D(s) - D(g)) (1 + ω u) e^(-ω u)

    (the decay of a critically damped spring over the path's progress, as a DMP absorbs a start
    offset, here over arc length with ω = ``BLEND_RATE``), and the path is moved by
    w D(x) + (1 - w) D_b(u) with w = exp(-(r / (c L))²), r the point's distance from the segment
    s-g of length L and c = ``width`` (default ``BLEND_WIDTH``): the warp where its control
    points (the start and
    the goal, conventionally) surround the path, and where the path strays farther than the
    segment is long, where the spline's affine part only extrapolates, the blend. A path whose
    ends coincide (L = 0) takes the blend everywhere. Returns (1 - w) (D_b - D).
    """
    x = np.asarray(path, dtype=float)
    f = np.asarray(mapped, dtype=float)
    disp = f - x
    steps = np.linalg.norm(np.diff(x, axis=-2), axis=-1)
    length = np.concatenate([np.zeros((*steps.shape[:-1], 1)), np.cumsum(steps, axis=-1)], -1)
    total = length[..., -1:]
    u = np.where(total > 0, length / np.where(total > 0, total, 1.0), 0.0)
    if x.shape[-2] > 1:
        u = np.where(total > 0, u, np.linspace(0.0, 1.0, x.shape[-2]))
    k = spring(u, BLEND_RATE)[..., None]
    start, goal = disp[..., :1, :], disp[..., -1:, :]
    blended = goal + (start - goal) * k
    s, g = x[..., :1, :], x[..., -1:, :]
    seg = g - s
    seg_sq = (seg * seg).sum(-1, keepdims=True)
    t = np.clip(((x - s) * seg).sum(-1, keepdims=True) / np.where(seg_sq > 0, seg_sq, 1.0), 0, 1)
    r_sq = ((x - s - t * seg) ** 2).sum(-1, keepdims=True)
    width_sq = width**2 * seg_sq
    w = np.where(seg_sq > 0, np.exp(-r_sq / np.where(seg_sq > 0, width_sq, 1.0)), 0.0)
    return (1.0 - w) * (blended - disp)


SIZE_EXPONENT = 0.5  # α: the template's shape is scaled by ρ^α (``scaled_correction``)


def straight_width(path: np.ndarray) -> float:
    """The blend's gate width for the template path (p, d) under ``"scaled"``: min(c, (L/D - 1)²)
    with L its length, D its start-goal distance and c = ``BLEND_WIDTH`` (c where D = 0).

    A template not much longer than its chord lies within the gate everywhere, so the spline
    would spread the start's offset along the whole reach; the narrower gate hands its farther
    parts to the blend's spring, as a DMP absorbs the offset early. Templates with L ≥ 2 D keep
    c; the width is at least 1e-3 (points on the chord keep the warp). Measured on the recorded
    sets (README, "Recorded demonstrations")."""
    x = np.asarray(path, dtype=float)
    chord = float(np.linalg.norm(x[-1] - x[0])) if len(x) else 0.0
    if chord <= 0:
        return BLEND_WIDTH
    length = float(np.linalg.norm(np.diff(x, axis=0), axis=1).sum())
    return max(min(BLEND_WIDTH, (length / chord - 1.0) ** 2), 1e-3)


def _arc_fraction(x: np.ndarray) -> np.ndarray:
    """Arc-length fraction (p,) along a path (p, d); normalised time where it has no length."""
    steps = np.linalg.norm(np.diff(x, axis=0), axis=1)
    length = np.concatenate([[0.0], np.cumsum(steps)])
    if length[-1] > 0:
        return length / length[-1]
    return np.linspace(0.0, 1.0, len(x)) if len(x) > 1 else np.zeros(1)


def scaled_correction(
    path: np.ndarray, source: np.ndarray, target: np.ndarray, lam: float, kernel: Kernel
) -> np.ndarray:
    """What to add to the warped path for the ``"scaled"`` displacement, (p, m, d).

    Per marker, with s, g its template path's ends, f the warp and A = ∂f/∂x at g, the size
    ratio the warp does not explain is ρ = |f(s) - f(g)| / |A (s - g)| (1 where the task's start
    and goal keep the distance the warp predicts at the goal). The template path is scaled about
    g by σ = ρ^α (α = ``SIZE_EXPONENT``), x̃ = g + σ (x - g); the template control points at s
    move to x̃(0) and the warp f̃ of those points maps x̃, with the ``"blend"`` correction of x̃
    (its gate width ``straight_width`` of the marker's template path: narrower for a template
    not much longer than its chord); the start's remaining offset f(s) - f̃(x̃(0)) decays by
    the blend's spring over arc fraction. Returns that path minus f(x).
    """
    x = np.asarray(path, dtype=float)
    src = np.asarray(source, dtype=float)
    dst = np.asarray(target, dtype=float)
    p, m, d = x.shape
    warp = fit_warp(src, dst, lam, kernel=kernel)
    base = warp.apply(x)
    out = np.zeros_like(x)
    tol = 1e-12 * max(1.0, float(np.abs(src).max(initial=0.0)))
    for k in range(m):
        xk = x[:, k]
        s, g = xk[0], xk[-1]
        chord = s - g
        length = float(np.linalg.norm(chord))
        if p < 2 or length == 0:
            continue
        h = 1e-4 * length
        probes = warp.apply(g + h * np.vstack([np.eye(d), -np.eye(d)]))  # g ± h e_i
        jac = ((probes[:d] - probes[d:]) / (2 * h)).T  # central differences, columns ∂f/∂x_i
        predicted = float(np.linalg.norm(jac @ chord))
        reached = float(np.linalg.norm(base[0, k] - base[-1, k]))
        if predicted <= 0 or reached <= 0:
            continue
        sigma = (reached / predicted) ** SIZE_EXPONENT
        scaled = g + sigma * (xk - g)
        moved = src.copy()
        moved[np.abs(src - s).max(1) <= tol] = scaled[0]
        refit = fit_warp(moved, dst, lam, kernel=kernel) if (moved != src).any() else warp
        y = refit.apply(scaled)
        y = y + blend_correction(scaled, y, straight_width(xk))
        u = _arc_fraction(xk)[:, None]
        y = y + (base[0, k] - y[0]) * spring(u, BLEND_RATE)
        out[:, k] = y - base[:, k]
    return out


DMP_RATE = 12.5  # a DMP's start-offset decay (1 + r t) e^(-r t): α_y / 2 of movement_primitives


def anchored_correction(
    path: np.ndarray,
    source: np.ndarray,
    target: np.ndarray,
    waypoints: list[np.ndarray],
    marker: int,
    lam: float,
    kernel: Kernel,
) -> np.ndarray:
    """What to add to the warped path where ``"auto"`` anchors a rigid-object task at its
    waypoints, (p, m, d); the other markers take ``scaled_correction``'s.

    For marker ``marker`` with s, g its template path's ends and f the warp: each waypoint w is
    given the step l nearest it on the template moved as a DMP moves a start and goal, x(t) +
    Δg + (Δs - Δg) (1 + 12.5 t) e^(-12.5 t) over normalised time t (Δs = f(s) - s, Δg =
    f(g) - g; ``DMP_RATE``, movement_primitives' critically damped spring), and the template is
    cut at those steps. Each piece, from its task end a (f(s) or a waypoint) to b (a waypoint or
    f(g)), is scaled about its far end by (|b - a| / |x_b - x_a|)^α (α = ``SIZE_EXPONENT``),
    translated onto b and given a's offset dying out by the blend's spring (1 + ω u) e^(-ω u)
    (ω = ``BLEND_RATE``, shifted and scaled to end at 0) over the piece's own arc-length
    fraction u, so that it runs from a to b exactly: between known points
    of the task path and with no scene between them, each piece moves as a start and a goal
    move the whole path under ``"scaled"``, without the spline's interpolation. Waypoints
    nearest the first or last step, or a step another waypoint took first, are left to IPA.
    """
    x = np.asarray(path, dtype=float)
    src = np.asarray(source, dtype=float)
    dst = np.asarray(target, dtype=float)
    out = scaled_correction(x, src, dst, lam, kernel)
    p = len(x)
    k = marker % x.shape[1]
    base = fit_warp(src, dst, lam, kernel=kernel).apply(x[:, k])
    xk = x[:, k]
    start, goal = base[0], base[-1]

    end = spring(1.0, BLEND_RATE)

    def to_zero(u: np.ndarray) -> np.ndarray:  # the spring shifted and scaled: 1 at 0, 0 at 1
        return ((spring(u, BLEND_RATE) - end) / (1.0 - end))[:, None]

    t = np.linspace(0.0, 1.0, p)[:, None]  # a DMP's own move: its phase is the template's time
    dmp = spring(t, DMP_RATE)
    moved = xk + (goal - xk[-1]) + ((start - xk[0]) - (goal - xk[-1])) * dmp
    steps: dict[int, np.ndarray] = {}
    for w in waypoints:
        w = np.asarray(w, dtype=float)
        step = int(np.argmin(((moved - w) ** 2).sum(1)))
        if 0 < step < p - 1 and step not in steps:
            steps[step] = w
    if not steps:
        return out
    knots = [0, *sorted(steps), p - 1]
    ends = [start, *(steps[step] for step in sorted(steps)), goal]
    y = np.empty_like(xk)
    for (i, j), (a, b) in zip(pairwise(knots), pairwise(ends), strict=True):
        piece = xk[i : j + 1]
        chord = float(np.linalg.norm(piece[-1] - piece[0]))
        reach = float(np.linalg.norm(b - a))
        if chord > 0 and reach > 0:
            piece = piece[-1] + (reach / chord) ** SIZE_EXPONENT * (piece - piece[-1])
        y[i : j + 1] = (
            piece
            + (b - piece[-1])
            + ((a - piece[0]) - (b - piece[-1])) * to_zero(_arc_fraction(piece))
        )
    out[:, k] = y - base
    return out


RIGID_TOLERANCE = 1e-6  # relative residual up to which control points moved as one rigid body


def rigid_beyond_start(path: np.ndarray, source: np.ndarray, target: np.ndarray) -> bool:
    """Whether the task's control points tell nothing of the scene's size but the start's place.

    ``path`` (p, d) or (p, m, d) is the template path, ``source`` and ``target`` (k, d) the
    control points. A control point is at a start when it is within 1e-12 of a marker's first
    path point q (per coordinate, times max(1, |q|)). True when at least one control point is at
    a start and the others, at least one, are the template's moved by one rigid motion: every
    distance between two of them kept within 4τ of the two distances' sum, the best rotation and
    translation (Kabsch) leaving every residual within τ times their extent, no reflection (τ =
    ``RIGID_TOLERANCE``), while the start pairs are not all carried by that motion (then the
    whole scene moved rigidly, the warp is that motion, the size ratio ρ is 1 and ``"scaled"``
    is ``"blend"``). Then the warp has only the start and one rigid object, an object of known
    geometry such as a tracked or modelled one, and nothing of how the space between them
    stretches, which is what ``displacement="auto"`` takes the size law of ``scaled_correction``
    for. Features found in two recordings are not rigid to that tolerance unless the scene is
    the same picture (the sample world's renders of one experiment's scene, whose task logs then
    take the size law), and a scene of several objects moved apart is not rigid at all: they
    keep the warp's own evidence (the ``"blend"`` correction). ``rigid_beyond_start_batch`` is
    the same test for a padded batch.
    """
    x = np.asarray(path, dtype=float)
    src = np.asarray(source, dtype=float)
    dst = np.asarray(target, dtype=float)
    starts = x[0].reshape(-1, src.shape[1])
    if len(src) >= 3 and _pair_moved(starts, src, dst):
        return False  # the 2nd and 3rd points, off the start, changed their distance
    if not (np.isfinite(src).all() and np.isfinite(dst).all() and np.isfinite(starts).all()):
        return False
    counts = np.array([len(src)], np.int64)
    return bool(_rigid_beyond_start(starts[None], src[None], dst[None], counts)[0])


def _pair_moved(starts: np.ndarray, src: np.ndarray, dst: np.ndarray) -> bool:
    """Whether the 2nd and 3rd control points (rows of ``src``, ``dst`` (k, d)), both off every
    start (rows of ``starts`` (m, d)), changed their distance by more than the tolerance: a
    condition of ``rigid_beyond_start`` read on a few Python floats (a single plan's test)."""
    d = src.shape[1]
    (s1, s2), (t1, t2) = src[1:3].tolist(), dst[1:3].tolist()
    for q in starts.tolist():
        near = 1e-12 * max(1.0, *map(abs, q)) * math.sqrt(d)  # all the full test puts at q
        if not (math.dist(s1, q) > near and math.dist(s2, q) > near):
            return False  # at a start, or a NaN: left to the full test
    before, after = math.dist(s1, s2), math.dist(t1, t2)
    return abs(after - before) > 4 * RIGID_TOLERANCE * (before + after)


def rigid_beyond_start_batch(
    starts: np.ndarray, source: np.ndarray, target: np.ndarray, counts: np.ndarray
) -> np.ndarray:
    """``rigid_beyond_start`` of B items at once → (B,) bool.

    ``starts`` (B, m, d) are the markers' first path points, ``source`` and ``target``
    (B, K, d) the control points padded past ``counts`` (B,) with anything. Items whose second
    and third control points are off the start and changed their distance are refused first
    (a study's row of feature-matched tasks costs a few element-wise passes over B).
    """
    src = np.asarray(source, dtype=float)
    dst = np.asarray(target, dtype=float)
    starts = np.asarray(starts, dtype=float)
    counts = np.asarray(counts)
    out = np.ones(len(src), bool)
    if src.shape[1] >= 3:
        tol = 1e-12 * np.maximum(1.0, np.abs(starts).max(-1))  # (B, m)
        (s1, s2), (t1, t2) = src[:, 1:3].swapaxes(0, 1), dst[:, 1:3].swapaxes(0, 1)
        off = (np.abs(s1[:, None] - starts).max(-1) > tol).all(1)
        off &= (np.abs(s2[:, None] - starts).max(-1) > tol).all(1)
        before = np.linalg.norm(s1 - s2, axis=-1)
        after = np.linalg.norm(t1 - t2, axis=-1)
        moved = np.abs(after - before) > 4 * RIGID_TOLERANCE * (before + after)
        out = ~(off & (counts >= 3) & moved)  # NaN stays in, for the full test
    if out.any():
        c = np.flatnonzero(out)
        out[c] = _rigid_beyond_start(starts[c], src[c], dst[c], counts[c])
    return out


def _rigid_beyond_start(starts, src, dst, counts) -> np.ndarray:
    """``rigid_beyond_start_batch`` without the first refusal."""
    K, d = src.shape[1:]
    real = np.arange(K)[None, :] < counts[:, None]
    finite = np.where(real, np.isfinite(src).all(-1) & np.isfinite(dst).all(-1), True).all(1)
    finite &= np.isfinite(starts).all((1, 2))  # NaN or inf: never rigid (the planner refuses it)
    keep = (real & finite[:, None])[..., None]  # padded rows may hold anything
    src, dst = np.where(keep, src, 0.0), np.where(keep, dst, 0.0)
    starts = np.where(finite[:, None, None], starts, np.inf)
    tol = 1e-12 * np.maximum(1.0, np.abs(np.where(np.isfinite(starts), starts, 0.0)).max(-1))
    gap = np.abs(src[:, :, None, :] - starts[:, None]).max(-1)  # (B, K, m)
    at_start = real & finite[:, None] & (gap <= tol[:, None, :]).any(2)
    rest = real & ~at_start
    n = rest.sum(1)
    out = at_start.any(1) & (n > 0)
    if out.any():  # every distance between two rest points kept
        c = np.flatnonzero(out)
        pair = rest[c, :, None] & rest[c, None, :]
        before = np.linalg.norm(src[c, :, None] - src[c, None], axis=-1)
        after = np.linalg.norm(dst[c, :, None] - dst[c, None], axis=-1)
        kept = np.abs(after - before) <= 4 * RIGID_TOLERANCE * (before + after)
        out[c] = np.where(pair, kept, True).all((1, 2))
    w = rest[..., None]
    safe = np.maximum(n, 1)[:, None]
    a = np.where(w, src - ((src * w).sum(1) / safe)[:, None], 0.0)
    b = np.where(w, dst - ((dst * w).sum(1) / safe)[:, None], 0.0)
    extent = np.maximum(np.abs(a).max((1, 2)), np.abs(b).max((1, 2)))
    extent = np.maximum(extent, 1e-300)
    if out.any():
        c = np.flatnonzero(out)
        u, _, vt = np.linalg.svd(a[c].transpose(0, 2, 1) @ b[c])
        flip = np.ones((len(c), d))
        sign = np.sign(np.linalg.det(u @ vt))
        flip[:, -1] = np.where(sign == 0, 1.0, sign)
        rotation = (u * flip[:, None, :]) @ vt  # a @ rotation ≈ b
        residual = np.abs(a[c] @ rotation - b[c]).max((1, 2))
        out[c] = residual <= RIGID_TOLERANCE * extent[c]
        # the start pairs carried by the same motion: the whole scene moved rigidly
        ca = ((src[c] * w[c]).sum(1) / safe[c])[:, None]
        cb = ((dst[c] * w[c]).sum(1) / safe[c])[:, None]
        moved = (src[c] - ca) @ rotation + cb
        off = np.abs(moved - dst[c]).max(-1)  # (len(c), K)
        reach = np.maximum(np.abs(src[c] - ca).max(-1), extent[c][:, None])
        carried = np.where(at_start[c], off <= RIGID_TOLERANCE * reach, True).all(1)
        out[c] &= ~carried
    return out
