"""Stereo geometry on rectified pixels: projection, triangulation, left-right feature matching."""

from __future__ import annotations

import numpy as np

from tpi_logs.template import Calibration, StereoCalibration
from tpi_logs.vision.smoothing import smooth_path

AT_INFINITY = 1e-12
"""Homogeneous coordinate of a unit DLT solution below which the point is at infinity."""


def project(points_3d: np.ndarray, cal: Calibration) -> np.ndarray:
    """Rectified pixels ``(..., 2)`` of left-optical-frame points ``(..., 3)`` through ``cal.P``."""
    points_3d = np.asarray(points_3d, dtype=np.float64)
    h = points_3d @ cal.P[:, :3].T + cal.P[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        return h[..., :2] / h[..., 2:3]


def depth_limit(stereo: StereoCalibration, min_disparity: float) -> float:
    """The depth ``f b / min_disparity`` (metres) whose disparity is ``min_disparity`` px.

    ``f = P_left[0,0]`` (rectified px) and ``b`` is ``stereo.baseline``; infinite for a
    ``min_disparity`` of 0 (no bound).
    """
    if not min_disparity >= 0:
        raise ValueError(f"min_disparity must be >= 0 px, got {min_disparity}")
    focal_baseline = stereo.left.P[0, 0] * stereo.baseline
    if min_disparity and not focal_baseline > 0:
        raise ValueError(f"stereo: f b must be positive to bound depth, got {focal_baseline}")
    return focal_baseline / min_disparity if min_disparity else np.inf


def triangulate(
    left: np.ndarray, right: np.ndarray, stereo: StereoCalibration, *, min_disparity: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """3-D points ``(..., 3)`` (metres, left optical frame) and reprojection errors ``(...)``.

    Linear DLT per point pair, vectorised; the error is the mean over both cameras of the pixel
    distance between the observation and the reprojection. NaN in either camera, a point that
    lands behind the cameras (a bad match), at infinity (parallel rays, zero disparity) or
    beyond ``depth_limit(stereo, min_disparity)`` gives NaN for that point and its error, without
    a floating-point warning. ``min_disparity`` (px) is the smallest disparity the pixels
    resolve: a point at depth ``Z`` has disparity ``d = f b / Z``, and one whose ``d`` is below
    the pixels' resolution cannot be told from zero disparity, so its depth is unknown
    (``triangulate_path`` passes the plan's grid step).
    """
    left = np.asarray(left, dtype=np.float64)
    right = np.asarray(right, dtype=np.float64)
    if left.shape != right.shape or left.shape[-1:] != (2,):
        raise ValueError(f"left {left.shape} and right {right.shape} must both be (..., 2)")
    shape = left.shape[:-1]
    uv = np.stack([left.reshape(-1, 2), right.reshape(-1, 2)], axis=1)  # (n, 2 cams, 2)
    ok = np.isfinite(uv).all(axis=(1, 2))
    points = np.full((uv.shape[0], 3), np.nan)
    errors = np.full(uv.shape[0], np.nan)
    if ok.any():
        P = np.stack([stereo.left.P, stereo.right.P])  # (2, 3, 4)
        obs = uv[ok]
        # rows u*P3 - P1 and v*P3 - P2 for each camera: (n, 4, 4)
        A = (obs[..., None] * P[None, :, 2:3, :] - P[None, :, :2, :]).reshape(-1, 4, 4)
        scale = np.linalg.norm(A, axis=2, keepdims=True)
        _, _, vt = np.linalg.svd(A / scale)
        h = vt[:, -1, :]  # unit norm: |w| = |h[3]| below AT_INFINITY is a point beyond 1e12 m
        far = np.abs(h[:, 3]) < AT_INFINITY  # parallel rays (zero disparity): no finite point
        X = np.divide(h[:, :3], h[:, 3:4], out=np.full((len(h), 3), np.nan), where=~far[:, None])
        err = np.mean(
            [
                np.linalg.norm(project(X, cal) - obs[:, c], axis=1)
                for c, cal in enumerate((stereo.left, stereo.right))
            ],
            axis=0,
        )
        # False for NaN: degenerate pairs are dropped with the ones behind and beyond
        front = (X[:, 2] > 0) & (X[:, 2] < depth_limit(stereo, min_disparity))
        X[~front] = np.nan
        err[~front] = np.nan
        points[ok], errors[ok] = X, err
    return points.reshape(*shape, 3), errors.reshape(shape)


def triangulate_path(
    left: np.ndarray, right: np.ndarray, stereo: StereoCalibration, *, grid: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """The 3-D path ``(p, m, 3)`` of a stereo plan on a ``grid``-px lattice, and per point the
    reprojection error ``(p, m)``: mean px distance of its projections from the two plans.

    Each camera's route is a lattice path chosen on its own, so its coordinates sit on the
    lattice value on either side of the smooth path they stand for (the minimum-energy route
    holds a coordinate until it must step, lagging up to one step). Triangulated as they are,
    the two cameras' steps disagree in disparity by a step now and then, which at f = 190 px,
    b = 68 mm, z = 0.4 m is 12 mm of depth: the 3-D path zig-zags and its length balloons. So
    each camera's plan is first read back as the smooth path it stands for — the paper's own
    Gaussian RBF smoothing (``smooth_path``), with one grid step as its bound — and that pair
    is triangulated. Every plan coordinate moves by at most ``grid``, the reprojection stays
    within ~``grid`` of both plans, and the plans themselves are left as they are. Measured on
    25 self-mappings of the 75-log sample study (time basis, vs the human 3-D path): APD 68 ->
    31 mm, MSD 89 -> 76 mm², R² 0.9982 -> 0.9986; half a step (0.5 px) gave APD 45 mm, two
    steps 29 mm; smoothing the disparity alone (one step) APD 28 mm but MSD 116 mm², R² 0.9981
    (the unsmoothed lateral coordinates no longer agree with it). Columns ``m`` are separate
    paths and runs between NaN are smoothed separately, so many plans padded with NaN to one
    length go in one call.

    The two plans are warped and routed each on its own, so nothing makes a pair of their
    points a stereo match: where they disagree (a row disagreement of several px, and columns
    off by as much, as the reprojection error shows) the disparity can shrink to nothing and
    the point lands metres away. Each coordinate is known to one grid step, so a disparity
    ``d = f b / Z`` below ``grid`` cannot be told from zero: points deeper than
    ``f b / grid`` (12.9 m for the sample rig, f = 190 px, b = 68 mm, grid 1 px) are NaN, as
    points at infinity are (``triangulate``'s ``min_disparity``). On the 150 x 150 sample study
    this drops the points of one template-task pair (4 cells, disparities down to 0.26 px,
    depths up to 32 m against a human path at 0.36-0.52 m, rows 7 px apart) and of no other
    cell; a bound on the reprojection error alone would not do: it exceeds 1 px in 14 368 of
    21 528 cells, most of them sound.
    """
    left = np.asarray(left, dtype=np.float64)
    right = np.asarray(right, dtype=np.float64)
    if left.shape != right.shape or left.ndim != 3 or left.shape[-1] != 2:
        raise ValueError(f"left {left.shape} and right {right.shape} must both be (p, m, 2)")
    points, _ = triangulate(
        smooth_path(left, smoothing_px=grid),
        smooth_path(right, smoothing_px=grid),
        stereo,
        min_disparity=grid,
    )
    error = np.mean(
        [
            np.linalg.norm(project(points, cal) - plan, axis=-1)
            for cal, plan in ((stereo.left, left), (stereo.right, right))
        ],
        axis=0,
    )
    return points, error


def descriptor_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distances ``(len(a), len(b))`` between two descriptor sets."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    sq = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return np.sqrt(np.maximum(sq, 0.0))


def best_matches(
    distances: np.ndarray, *, ratio: float, mutual: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Row→column matches by Lowe's ratio test (inf marks forbidden pairs), optionally mutual."""
    n_rows, n_cols = distances.shape
    if n_rows == 0 or n_cols == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    rows = np.arange(n_rows)
    best = np.argmin(distances, axis=1)
    d1 = distances[rows, best]
    d2 = np.partition(distances, 1, axis=1)[:, 1] if n_cols > 1 else np.full(n_rows, np.inf)
    keep = np.isfinite(d1) & (d1 < ratio * d2)
    if mutual:
        keep &= np.argmin(distances, axis=0)[best] == rows
    return rows[keep], best[keep]


def stereo_match(
    left_points: np.ndarray,
    left_desc: np.ndarray,
    right_points: np.ndarray,
    right_desc: np.ndarray,
    stereo: StereoCalibration,
    *,
    max_dy: float = 1.5,
    ratio: float = 0.8,
    min_depth: float = 0.15,
    max_depth: float = np.inf,
) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(i, j)`` of left features ``i`` matched to right features ``j``.

    Candidates lie on the rectified epipolar line (``|v_l - v_r| <= max_dy``) with a positive
    disparity (a depth between ``min_depth`` and ``max_depth`` metres); among them the nearest
    descriptor wins if it passes the ratio test and the match is mutual.
    """
    lp = np.asarray(left_points, dtype=np.float64).reshape(-1, 2)
    rp = np.asarray(right_points, dtype=np.float64).reshape(-1, 2)
    distances = descriptor_distances(left_desc, right_desc)
    # disparity in the common rectified frame: (u_l - cx_l) - (u_r - cx_r) = f * b / Z
    disparity = (lp[:, None, 0] - stereo.left.P[0, 2]) - (rp[None, :, 0] - stereo.right.P[0, 2])
    focal_baseline = stereo.left.P[0, 0] * stereo.baseline
    allowed = (
        (np.abs(lp[:, None, 1] - rp[None, :, 1]) <= max_dy)
        & (disparity > focal_baseline / max_depth)
        & (disparity < focal_baseline / min_depth)
    )
    distances[~allowed] = np.inf
    return best_matches(distances, ratio=ratio, mutual=True)
