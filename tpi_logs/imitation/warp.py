"""Thin-plate spline warp from template control points to task control points (paper, eqs 2-8).

Kernels (``kernel=``, scipy ``RBFInterpolator``'s names): ``"thin_plate_spline"`` φ(r) = r² log r,
the paper's eq (5), the default in 2-D and 3-D; ``"linear"`` φ(r) = -r, the biharmonic Green's
function in three dimensions (the map minimising the 3-D bending energy ∫ |∇²f|²). The default is
chosen by measurement: on the recorded demonstrations of ``../shared/realdemos`` the r² log r
warp is closer to the human than -r in 3-D (mean arc-length MSD relative to DMP 0.31 against 0.53
on 3D_Cshape_bottom, 1.00 against 1.13 on 3D_viapoint_3) and on 9 of the 10 LASA shapes in 2-D
(README, "Recorded demonstrations"); -r is smooth nowhere at its centres (a cusp), which a re-warp
through a waypoint turns into a kink of the path. With regulariser λ
the system of eq (8) becomes ``[[Φ + λI, L], [Lᵀ, 0]]``; λ = 0 interpolates exactly. The system is
solved in normalised coordinates (control points centred, unit RMS radius) for conditioning.

Degenerate control points are handled on purpose and always leave a warning in ``Warp.warnings``:
duplicate template points are merged (their task points averaged); fewer than d+1 affinely
independent template points fall back to a lower-order map: one point → translation; collinear
points → similarity from the start pair (first) and the goal pair (the one farthest from it);
coplanar points in 3-D → affine (least squares in the plane, the normal mapped to the normal of the
image plane with the mean in-plane scale). NaN or inf raises ``TpiError``.

Beyond the spline, the displacement models of ``imitate(displacement=...)``: ``blend_correction``
("blend") and ``scaled_correction`` ("scaled"), each what to add to the warped path, and
``rigid_beyond_start``, the test of "auto" that picks one of them from the control points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from tpi_logs.choices import KERNELS, Kernel, check
from tpi_logs.errors import InvalidArgumentError

_RANK_TOL = 1e-9  # relative singular value below which template points are affinely dependent
_DUP_TOL = 1e-9  # relative distance below which two template points are duplicates


_DEGREE = {"thin_plate_spline": 2, "linear": 1}  # φ(s r) = s^degree φ(r), up to an affine term


def _kernel(sq: np.ndarray, kernel: str) -> np.ndarray:
    """φ from squared distances, in place: r² log r = ½ r² log r² (0 at r = 0), or -r."""
    if kernel == "thin_plate_spline":
        out = np.log(sq + 1e-300)  # finite at r = 0, where the factor r² makes φ exactly 0
        out *= sq
        out *= 0.5
        return out
    out = np.sqrt(sq)
    out *= -1.0
    return out


def _sqdist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances between (..., n, d) and (..., k, d) → (..., n, k)."""
    sq = np.zeros((*np.broadcast_shapes(a.shape[:-2], b.shape[:-2]), a.shape[-2], b.shape[-2]))
    for i in range(a.shape[-1]):
        diff = np.subtract(a[..., :, None, i], b[..., None, :, i])
        diff *= diff
        sq += diff
    return sq


@dataclass
class Warp:
    """One fitted warp f: template space → task space; ``apply`` maps points of shape (..., d).

    ``bending_energy`` is ω·Φω summed over output coordinates, in the input's units (it is
    proportional to E_f of eq 3 and 0 exactly when the warp is affine). ``kind`` is "tps",
    "affine", "similarity" or "translation"; ``warnings`` says why a lower-order map was used.
    """

    centre: np.ndarray  # (d,) normalisation centre of the template control points
    scale: float  # normalisation scale (RMS distance from the centre)
    control: np.ndarray  # (k, d) template control points, normalised
    weights: np.ndarray  # (k, d) kernel weights ω
    affine: np.ndarray  # (d+1, d) affine part [a0; A] acting on normalised coordinates
    bending_energy: float
    kind: str
    warnings: tuple[str, ...] = ()
    kernel: Kernel = "thin_plate_spline"

    @property
    def dim(self) -> int:
        """Spatial dimension d."""
        return self.control.shape[1]

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map points (..., d) of template space into task space."""
        pts = np.asarray(points, dtype=float)
        x = (pts.reshape(-1, self.dim) - self.centre) / self.scale
        out = _apply(
            x[None], self.control[None], self.weights[None], self.affine[None], self.kernel
        )
        return out[0].reshape(pts.shape)


@dataclass
class WarpBatch:
    """B warps fitted at once on padded control points; ``mask`` (B, k) marks the real ones."""

    centre: np.ndarray  # (B, d)
    scale: np.ndarray  # (B,)
    control: np.ndarray  # (B, k, d) normalised; padded rows are ignored
    weights: np.ndarray  # (B, k, d); 0 on padded rows
    affine: np.ndarray  # (B, d+1, d)
    mask: np.ndarray  # (B, k) bool
    bending_energy: np.ndarray  # (B,)
    kinds: list[str]
    warnings: list[tuple[str, ...]]
    kernel: Kernel = "thin_plate_spline"

    def __len__(self) -> int:
        return len(self.scale)

    def __getitem__(self, i: int) -> Warp:
        k = int(self.mask[i].sum())  # real rows come first
        return Warp(
            self.centre[i],
            float(self.scale[i]),
            self.control[i, :k],
            self.weights[i, :k],
            self.affine[i],
            float(self.bending_energy[i]),
            self.kinds[i],
            self.warnings[i],
            self.kernel,
        )

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map points (B, n, d) of each template space through its own warp → (B, n, d)."""
        pts = np.asarray(points, dtype=float)
        x = (pts - self.centre[:, None, :]) / self.scale[:, None, None]
        return _apply(x, self.control, self.weights, self.affine, self.kernel)


def _apply(x, control, weights, affine, kernel) -> np.ndarray:
    """f(x) = a0 + A x + Σ ω_i φ(|x - c_i|) on normalised points x (B, n, d).

    The kernel matrix is built as (B, k, n), points last, so its inner loops run over n.
    """
    phi = _kernel(_sqdist(control, x), kernel)  # (B, k, n)
    bend = np.matmul(weights.transpose(0, 2, 1), phi)  # (B, d, n); padded ω are 0
    return affine[:, None, 0, :] + x @ affine[:, 1:, :] + bend.transpose(0, 2, 1)


def fit_warp(
    source: np.ndarray,
    target: np.ndarray,
    lam: float = 0.0,
    *,
    kernel: Kernel = "thin_plate_spline",
) -> Warp:
    """Fit the thin-plate spline taking template points ``source`` (k, d) to ``target`` (k, d).

    ``kernel`` is the radial kernel φ (``KERNELS``, see the module docstring).
    """
    src = np.asarray(source, dtype=float)
    dst = np.asarray(target, dtype=float)
    if src.ndim != 2 or src.shape != dst.shape:
        raise InvalidArgumentError(
            f"control points: template {src.shape} and task {dst.shape} must both be (k, d)"
        )
    return fit_warps(src[None], dst[None], lam=lam, kernel=kernel)[0]


def fit_warps(
    sources: np.ndarray,
    targets: np.ndarray,
    mask: np.ndarray | None = None,
    *,
    lam: float = 0.0,
    kernel: Kernel = "thin_plate_spline",
) -> WarpBatch:
    """Fit B warps at once: ``sources``/``targets`` (B, k, d) padded, ``mask`` (B, k) real rows.

    The real rows of each warp come first (``mask`` rows are True then False).

    Regular problems are solved as one stacked (k+d+1) linear system; degenerate ones (see the
    module docstring) are fitted one by one with their documented fallback.
    """
    src = np.asarray(sources, dtype=float)
    dst = np.asarray(targets, dtype=float)
    if src.ndim != 3 or src.shape != dst.shape or src.shape[-1] not in (2, 3):
        raise InvalidArgumentError(
            f"control points: template {src.shape} and task {dst.shape} must both be (B, k, 2|3)"
        )
    if not np.isfinite(lam) or lam < 0:
        raise InvalidArgumentError(f"warp: regularisation λ must be finite and >= 0, got {lam}")
    B, k, d = src.shape
    kernel = check("kernel", kernel, KERNELS)
    mask = np.ones((B, k), bool) if mask is None else np.array(mask, bool)
    src = np.where(mask[..., None], src, 0.0)  # padded rows may hold anything
    dst = np.where(mask[..., None], dst, 0.0)
    if not (np.isfinite(src).all() and np.isfinite(dst).all()):
        b, i = np.argwhere(~(np.isfinite(src).all(-1) & np.isfinite(dst).all(-1)))[0]
        raise InvalidArgumentError(f"control points: pair {i} of warp {b} contains NaN or inf")
    if (mask[:, 1:] & ~mask[:, :-1]).any():
        raise InvalidArgumentError(
            "control points: the mask must mark a prefix of each warp's rows"
        )
    if not k or not mask[:, 0].all():  # a prefix mask is empty exactly when its first row is off
        raise InvalidArgumentError("control points: a warp needs at least one control pair")
    centre, scale, x = _normalise(src, mask)
    dist = _sqdist(x, x)
    pair = mask[:, :, None] & mask[:, None, :] & ~np.eye(k, dtype=bool)
    duplicate = (pair & (dist <= _DUP_TOL**2)).any((1, 2))
    sv = np.linalg.svd(x, compute_uv=False)  # padded rows are 0 and add nothing
    rank = (sv > _RANK_TOL * np.maximum(sv[:, :1], 1e-300)).sum(1)
    regular = ~duplicate & (rank == d)

    weights = np.zeros_like(x)
    affine = np.zeros((B, d + 1, d))
    energy = np.zeros(B)
    if regular.any():
        r = slice(None) if regular.all() else regular  # views, not copies, in the usual case
        weights[r], affine[r], energy[r] = _solve_tps(
            x[r], dst[r], dist[r], mask[r], lam, scale[r], kernel
        )
    kinds = ["tps"] * B
    warnings: list[tuple[str, ...]] = [()] * B
    for b in np.flatnonzero(~regular):
        one = _fit_degenerate(src[b][mask[b]], dst[b][mask[b]], lam, kernel)
        keep = np.zeros(k, bool)
        keep[: len(one.control)] = True
        centre[b], scale[b], energy[b], kinds[b], warnings[b] = (
            one.centre,
            one.scale,
            one.bending_energy,
            one.kind,
            one.warnings,
        )
        x[b], weights[b], mask[b] = 0.0, 0.0, keep
        x[b][keep], weights[b][keep], affine[b] = one.control, one.weights, one.affine
    return WarpBatch(centre, scale, x, weights, affine, mask, energy, kinds, warnings, kernel)


def _normalise(src: np.ndarray, mask: np.ndarray):
    """Centre (B, d), RMS scale (B,) and normalised points (B, k, d) of the masked points."""
    w = mask[..., None]
    n = mask.sum(1)
    centre = (src * w).sum(1) / n[:, None]
    centred = (src - centre[:, None]) * w
    scale = np.sqrt((centred**2).sum((1, 2)) / n)
    scale = np.where(scale > 0, scale, 1.0)
    return centre, scale, centred / scale[:, None, None]


def _solve_tps(x, dst, sq, mask, lam, scale, kernel):
    """Solve the stacked systems of eq (8) (+λI) for normalised, regular control points."""
    B, k, d = x.shape
    m = mask.astype(float)
    A = np.zeros((B, k + d + 1, k + d + 1))
    phi = _kernel(sq, kernel) * m[:, :, None] * m[:, None, :]
    eye = np.eye(k)
    # λ is in the units of the kernel in original coordinates; ours is normalised by `scale`.
    degree = _DEGREE[kernel]
    lam_n = lam / scale**degree
    A[:, :k, :k] = phi + eye * np.where(mask, lam_n[:, None], 1.0)[:, None, :]
    L = np.concatenate([m[..., None], x * m[..., None]], axis=2)
    A[:, :k, k:] = L
    A[:, k:, :k] = L.transpose(0, 2, 1)
    rhs = np.zeros((B, k + d + 1, d))
    rhs[:, :k] = dst * m[..., None]
    sol = np.linalg.solve(A, rhs)
    weights, affine = sol[:, :k], sol[:, k:]
    energy = np.einsum("bid,bij,bjd->b", weights, phi, weights) / scale**degree
    return weights, affine, np.maximum(energy, 0.0)


def _fit_degenerate(src: np.ndarray, dst: np.ndarray, lam: float, kernel: Kernel) -> Warp:
    """Merge duplicate template points, then fit TPS or the documented lower-order map."""
    d = src.shape[1]
    notes: list[str] = []
    _, _, x = _normalise(src[None], np.ones((1, len(src)), bool))
    near = _sqdist(x[0], x[0]) <= _DUP_TOL**2
    groups = np.argmax(near, axis=1)  # each point's first near-duplicate (itself if none)
    reps = np.unique(groups)
    if len(reps) < len(src):
        index = np.searchsorted(reps, groups)
        merged = np.zeros((len(reps), d))
        np.add.at(merged, index, dst)
        merged /= np.bincount(index)[:, None]
        spread = float(np.abs(dst - merged[index]).max())
        notes.append(
            f"merged {len(src) - len(reps)} duplicate template control point(s)"
            + (f"; their task points differed by up to {spread:.3g}, averaged" if spread else "")
        )
        src, dst = src[reps], merged
    mask = np.ones((1, len(src)), bool)
    centre, scale, x = _normalise(src[None], mask)
    sv = np.linalg.svd(x[0], compute_uv=False)
    rank = int((sv > _RANK_TOL * max(sv[0], 1e-300)).sum()) if sv[0] > 0 else 0
    if rank == d:
        w, a, e = _solve_tps(x, dst[None], _sqdist(x, x), mask, lam, scale, kernel)
        return Warp(
            centre[0], float(scale[0]), x[0], w[0], a[0], float(e[0]), "tps", tuple(notes), kernel
        )
    if rank == 0:
        M = np.eye(d)
        kind = "translation"
    elif rank == 1:
        M = _similarity(src[0], dst[0], *_goal(src, dst))
        kind = "similarity"
    else:
        M = _planar_affine(src, dst)
        kind = "affine"
    t = dst.mean(0) - src.mean(0) @ M.T if kind != "similarity" else dst[0] - src[0] @ M.T
    notes.append(
        f"{len(src)} control point(s) of affine rank {rank} < {d}: fell back to a {kind} map"
    )
    # f(x) = t + M x; with x = c + s x̃: a0 = t + M c, A = s M (rows act on x̃).
    centre, scale = src.mean(0), 1.0
    affine = np.vstack([t + M @ centre, scale * M.T])
    zeros = np.zeros((0, d))
    return Warp(centre, scale, zeros, zeros, affine, 0.0, kind, tuple(notes), kernel)


def _goal(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The goal pair: the template control point farthest from the start one."""
    j = int(np.argmax(((src - src[0]) ** 2).sum(1)))
    return src[j], dst[j]


def _similarity(s0, t0, s1, t1) -> np.ndarray:
    """Linear part (d, d) of the similarity taking s0→t0 and s1→t1 with the least rotation."""
    u, v = s1 - s0, t1 - t0
    nu, nv = np.linalg.norm(u), np.linalg.norm(v)
    a, b = u / nu, v / max(nv, 1e-300)
    scale = nv / nu
    if len(u) == 2:
        c, s = float(a @ b), float(a[0] * b[1] - a[1] * b[0])
        return scale * np.array([[c, -s], [s, c]])
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a @ b)
    if s < 1e-12:  # parallel or antiparallel
        if c > 0:
            return scale * np.eye(3)
        perp = np.eye(3)[np.argmin(np.abs(a))]
        n = np.cross(a, perp) / np.linalg.norm(np.cross(a, perp))
        return scale * (2 * np.outer(n, n) - np.eye(3))
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return scale * (np.eye(3) + K + K @ K * ((1 - c) / s**2))


def _planar_affine(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Linear part (3, 3) for coplanar 3-D template points; the plane normal keeps its length."""
    cs, cd = src - src.mean(0), dst - dst.mean(0)
    _, _, vt = np.linalg.svd(cs)
    e1, e2 = vt[:2]
    normal = np.cross(e1, e2)
    coords = cs @ vt[:2].T  # (k, 2) in-plane coordinates
    B, *_ = np.linalg.lstsq(coords, cd, rcond=None)  # (2, 3): images of e1 and e2
    n_img = np.cross(B[0], B[1])
    size = np.sqrt(np.linalg.norm(n_img))
    n_img = n_img / size if size > 0 else normal
    return np.column_stack([B[0], B[1], n_img]) @ np.vstack([e1, e2, normal])


BLEND_WIDTH = 1.0  # gate width c: distance from the start-goal segment, in segment lengths
BLEND_RATE = 6.0  # ω of the start displacement's decay (1 + ω u) e^(-ω u) over arc fraction u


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
    k = ((1.0 + BLEND_RATE * u) * np.exp(-BLEND_RATE * u))[..., None]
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
        y = y + (base[0, k] - y[0]) * ((1.0 + BLEND_RATE * u) * np.exp(-BLEND_RATE * u))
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

    end = (1.0 + BLEND_RATE) * np.exp(-BLEND_RATE)

    def spring(u: np.ndarray) -> np.ndarray:  # 1 at u = 0, 0 at u = 1
        return (((1.0 + BLEND_RATE * u) * np.exp(-BLEND_RATE * u) - end) / (1.0 - end))[:, None]

    t = np.linspace(0.0, 1.0, p)[:, None]  # a DMP's own move: its phase is the template's time
    dmp = (1.0 + DMP_RATE * t) * np.exp(-DMP_RATE * t)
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
        y[i : j + 1] = piece + (b - piece[-1]) + ((a - piece[0]) - (b - piece[-1])) * spring(
            _arc_fraction(piece)
        )
    out[:, k] = y - base
    return out


RIGID_TOLERANCE = 1e-6  # relative residual up to which control points moved as one rigid body


def rigid_beyond_start(path: np.ndarray, source: np.ndarray, target: np.ndarray) -> bool:
    """Whether the task's control points tell nothing of the scene's size but the start's place.

    ``path`` (p, d) or (p, m, d) is the template path, ``source`` and ``target`` (k, d) the
    control points. A control point is at a start when it is within 1e-12 of a marker's first
    path point q (per coordinate, times max(1, |q|)). True when at least one control point is
    at a start and the others, at least one, are the template's moved by one rigid motion:
    every distance between two of them kept within 4τ of the two distances' sum, the best
    rotation and translation (Kabsch) leaving every residual within τ times their extent, no
    reflection (τ = ``RIGID_TOLERANCE``), while the start pairs are not all carried by that
    motion (then the whole scene moved rigidly, the warp is that motion, the size ratio ρ is 1
    and ``"scaled"`` is ``"blend"``). Then the warp has only the start and one rigid object, an
    object of known geometry such as a tracked or modelled one, and nothing of how the space
    between them stretches, which is what ``displacement="auto"`` takes the size law of
    ``scaled_correction`` for; features found in images are not rigid to that tolerance, and a
    scene of several objects moved apart is not rigid at all, so they keep the warp's own
    evidence (the ``"blend"`` correction). ``rigid_beyond_start_batch`` is the same test for a
    padded batch.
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
