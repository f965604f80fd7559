"""Raw (distorted) pixels to undistorted, rectified pixels of ``P`` and back.

Lens models are those of ``sensor_msgs/CameraInfo``: ``plumb_bob`` (k1 k2 p1 p2 k3),
``rational_polynomial`` (k1 k2 p1 p2 k3 k4 k5 k6), both OpenCV's pinhole model, and
``equidistant`` (k1..k4, the Kannala-Brandt fisheye model of ``cv2.fisheye``).

We undistort *points*, not images: markers and SIFT keypoints are found on the raw frames and
only their positions are mapped, which is exact to the iteration tolerance, costs microseconds,
and keeps the detectors away from the interpolation blur a remap adds. ``undistort_image`` is
kept for viewers that want to show the rectified picture.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from tpi_logs.template import Calibration

MODELS: tuple[str, ...] = ("plumb_bob", "rational_polynomial", "equidistant")
"""Distortion models mapped here (``Calibration.distortion_model``)."""

PINHOLE_LENGTHS: tuple[int, ...] = (4, 5, 8, 12, 14)
"""The coefficient counts OpenCV's pinhole model takes: k1 k2 p1 p2, then k3, then k4 k5 k6, then
s1..s4, then tau_x tau_y."""


def pinhole_coefficients(D: np.ndarray) -> np.ndarray | None:
    """``D`` as OpenCV's pinhole model takes it: zeros appended up to the next of
    ``PINHOLE_LENGTHS`` (a missing coefficient is a zero one, so the lens is the same), trailing
    zeros beyond 14 dropped; None when more than 14 coefficients are non-zero (no such model)."""
    D = np.asarray(D, dtype=np.float64).reshape(-1)
    if D.size == 0 or D.size in PINHOLE_LENGTHS:
        return D
    if D.size > PINHOLE_LENGTHS[-1]:
        return D[: PINHOLE_LENGTHS[-1]] if not D[PINHOLE_LENGTHS[-1] :].any() else None
    size = next(n for n in PINHOLE_LENGTHS if n >= D.size)
    return np.concatenate([D, np.zeros(size - D.size)])


_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-10)
"""Iterate the inverse distortion to convergence (OpenCV's default is a fixed 5 steps)."""

ROUND_TRIP_PX = 0.01
"""An undistorted point must re-distort to within this of its raw pixel, or it is NaN."""


def _finite_rows(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flatten ``(..., 2)`` points to ``(n, 2)`` float64 and mark the rows without NaN."""
    points = np.asarray(points, dtype=np.float64)
    if points.shape[-1:] != (2,):
        raise ValueError(f"expected points of shape (..., 2), got {points.shape}")
    flat = points.reshape(-1, 2)
    return flat, np.isfinite(flat).all(axis=1)


def undistort_points(raw: np.ndarray, cal: Calibration) -> np.ndarray:
    """Map raw pixels ``(..., 2)`` to undistorted rectified pixels of ``cal.P``; NaN stays NaN.

    A raw pixel the lens model cannot invert (beyond the fold of a strong polynomial
    distortion, where re-distorting misses it by more than ``ROUND_TRIP_PX``) also gives NaN.
    """
    flat, ok = _finite_rows(raw)
    out = np.full_like(flat, np.nan)
    if ok.any():
        src = np.ascontiguousarray(flat[ok]).reshape(-1, 1, 2)
        if _fisheye(cal):
            dst = cv2.fisheye.undistortPoints(
                src, cal.K, _fisheye_d(cal), R=cal.R, P=cal.P[:3, :3], criteria=_CRITERIA
            )
        else:
            dst = cv2.undistortPoints(
                src, cal.K, cal.D, R=cal.R, P=cal.P[:3, :3], criteria=_CRITERIA
            )
        dst = dst.reshape(-1, 2)
        missed = np.linalg.norm(distort_points(dst, cal) - flat[ok], axis=1) > ROUND_TRIP_PX
        dst[missed] = np.nan
        out[ok] = dst
    return out.reshape(np.shape(raw))


def distort_points(rectified: np.ndarray, cal: Calibration) -> np.ndarray:
    """Map undistorted rectified pixels ``(..., 2)`` back to raw pixels (for overlays on raw)."""
    flat, ok = _finite_rows(rectified)
    out = np.full_like(flat, np.nan)
    if ok.any():
        homogeneous = np.column_stack([flat[ok], np.ones(int(ok.sum()))])
        rays = homogeneous @ np.linalg.inv(cal.P[:3, :3]).T @ cal.R  # R^T applied to each row
        rays = np.ascontiguousarray(rays).reshape(-1, 1, 3)
        if _fisheye(cal):
            behind = rays[:, 0, 2] <= 0
            raw, _ = cv2.fisheye.projectPoints(
                rays, np.zeros((1, 1, 3)), np.zeros((1, 1, 3)), cal.K, _fisheye_d(cal)
            )
            raw = raw.reshape(-1, 2)
            raw[behind] = np.nan
        else:
            raw = _pinhole(rays.reshape(-1, 3), cal.K, cal.D)
        out[ok] = raw.reshape(-1, 2)
    return out.reshape(np.shape(rectified))


def _pinhole(rays: np.ndarray, K: np.ndarray, D: np.ndarray) -> np.ndarray:
    """``cv2.projectPoints`` of rays ``(n, 3)`` through OpenCV's pinhole model (no rotation or
    translation), the same float64 operations in the same order, so the same pixels bit for bit
    (``tests/vision/test_undistort.py`` holds it to OpenCV), without the Jacobian OpenCV's
    Python binding always computes (15 numbers per point: most of its time on a plan's clouds).
    Tilted sensors (coefficients 13-14) go to OpenCV."""
    d = np.asarray(D, dtype=np.float64).ravel()
    if d.size > 12 and np.any(d[12:] != 0):
        raw, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D)
        return raw.reshape(-1, 2)
    k = np.zeros(12)
    k[: min(12, d.size)] = d[:12]
    # OpenCV applies R = I and t = 0 first: 1*X + 0*Y + 0*Z + 0, which is X + 0.0
    x, y, z = (rays[:, i] + 0.0 for i in range(3))
    with np.errstate(divide="ignore"):
        inv = np.where(z != 0, 1.0 / z, 1.0)
    x, y = x * inv, y * inv
    r2 = x * x + y * y
    r4 = r2 * r2
    r6 = r4 * r2
    a1, a2, a3 = 2 * x * y, r2 + 2 * x * x, r2 + 2 * y * y
    cdist = 1 + k[0] * r2 + k[1] * r4 + k[4] * r6
    icdist2 = 1.0 / (1 + k[5] * r2 + k[6] * r4 + k[7] * r6)
    xd = x * cdist * icdist2 + k[2] * a1 + k[3] * a2 + k[8] * r2 + k[9] * r4
    yd = y * cdist * icdist2 + k[2] * a3 + k[3] * a1 + k[10] * r2 + k[11] * r4
    return np.column_stack([xd * K[0, 0] + K[0, 2], yd * K[1, 1] + K[1, 2]])


def _fisheye(cal: Calibration) -> bool:
    return cal.distortion_model == "equidistant"


def _fisheye_d(cal: Calibration) -> np.ndarray:
    """The four fisheye coefficients (shorter D padded with zeros)."""
    d = np.zeros(4)
    d[: min(4, cal.D.size)] = cal.D[:4]
    return d


@lru_cache(maxsize=8)
def _maps(key: bytes, width: int, height: int, fisheye: bool) -> tuple[np.ndarray, np.ndarray]:
    """The remap tables of one calibration; ``key`` carries K, D, R and P as float64 bytes."""
    values = np.frombuffer(key, dtype=np.float64)
    K, R, P = values[:9].reshape(3, 3), values[9:18].reshape(3, 3), values[18:30].reshape(3, 4)
    D = values[30:]
    if fisheye:
        return cv2.fisheye.initUndistortRectifyMap(
            K, D[:4], R, P[:3, :3], (width, height), cv2.CV_32FC1
        )
    return cv2.initUndistortRectifyMap(K, D, R, P[:3, :3], (width, height), cv2.CV_32FC1)


def undistort_image(image: np.ndarray, cal: Calibration) -> np.ndarray:
    """The undistorted rectified image of ``cal.P`` (bilinear remap; tables cached per cal)."""
    D = _fisheye_d(cal) if _fisheye(cal) else cal.D
    parts = [np.asarray(a, dtype=np.float64).ravel() for a in (cal.K, cal.R, cal.P, D)]
    key = np.concatenate(parts).tobytes()
    map_x, map_y = _maps(key, cal.width, cal.height, _fisheye(cal))
    return cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
