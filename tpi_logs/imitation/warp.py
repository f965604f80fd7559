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

What is added to the warped path beyond the spline (``imitate(displacement=...)``) is
``tpi_logs.imitation.displacement``'s.
"""

from __future__ import annotations

from dataclasses import dataclass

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
