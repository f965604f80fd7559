"""Scene features (paper, III): SIFT keypoints and descriptors, matching, and each one's role.

SIFT runs on the *raw* grayscale frame and only the keypoint positions are undistorted: a
remap would resample (blur) the image and change the scale space SIFT detects in, while the
descriptor of a small patch hardly notices the lens; mapping the points is exact.

Role rule (what the planner can rely on), applied to stereo-matched, triangulated features:
1. no stereo match, or depth ``z > max_depth`` (beyond the workspace: the wall) -> BACKGROUND;
2. within ``arm_radius`` of the demonstrator's arm at rest (the polyline through the markers)
   -> BACKGROUND (it moves; it is not the scene);
3. within ``waypoint_radius`` of a waypoint -> WAYPOINT;
4. with a known goal (a template: where the hand ends, the grasp point): within
   ``target_radius`` of it -> TARGET, else BACKGROUND; without a goal (a task scene) every
   remaining feature is a TARGET candidate, to be matched against the template's targets.
START is not a feature role here: the start is the hand marker at the first frame
(``Scene.start``). Both cameras' features share the role of their stereo partner.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

from tpi_logs.template import Calibration, Features, Role, StereoCalibration
from tpi_logs.vision.stereo import stereo_match, triangulate
from tpi_logs.vision.undistort import undistort_points
from tpi_logs.vision.units import rectified_px

MAX_DEPTH = 1.0  # m: farther is beyond the workspace
TARGET_RADIUS = 0.12  # m around the grasp point
WAYPOINT_RADIUS = 0.05  # m around a waypoint
ARM_RADIUS = 0.06  # m around the arm's marker polyline


def extract_features(
    image_rgb: np.ndarray, cal: Calibration, *, mask: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """SIFT on a raw RGB frame: undistorted points (n, 2), descriptors (n, 128) float32, raw (n, 2).

    ``mask`` (H, W), nonzero where features may be detected, is in raw pixels.
    """
    gray = cv2.cvtColor(np.asarray(image_rgb), cv2.COLOR_RGB2GRAY)
    if mask is not None:
        mask = (np.asarray(mask) > 0).astype(np.uint8)
    keypoints, descriptors = cv2.SIFT_create().detectAndCompute(gray, mask)
    if descriptors is None:
        return np.zeros((0, 2)), np.zeros((0, 128), np.float32), np.zeros((0, 2))
    raw = np.array([kp.pt for kp in keypoints], dtype=np.float64).reshape(-1, 2)
    return undistort_points(raw, cal), descriptors.astype(np.float32), raw


def _polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each point (n, 3) to a polyline (k, 3)."""
    if len(polyline) == 1:
        return np.linalg.norm(points - polyline[0], axis=1)
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.einsum("nkd,kd->nk", points[:, None] - a, ab) / np.maximum((ab * ab).sum(1), 1e-12)
    closest = a + np.clip(t, 0.0, 1.0)[..., None] * ab
    return np.linalg.norm(points[:, None] - closest, axis=2).min(axis=1)


def assign_roles(
    points_3d: np.ndarray,
    *,
    goal_3d: np.ndarray | None = None,
    waypoints_3d: np.ndarray | None = None,
    arm_3d: np.ndarray | None = None,
    max_depth: float = MAX_DEPTH,
    target_radius: float = TARGET_RADIUS,
    waypoint_radius: float = WAYPOINT_RADIUS,
    arm_radius: float = ARM_RADIUS,
) -> np.ndarray:
    """Roles (n,) uint8 of features at ``points_3d`` (n, 3), NaN if unmatched (module docstring)."""
    points = np.asarray(points_3d, dtype=np.float64).reshape(-1, 3)
    roles = np.full(len(points), int(Role.BACKGROUND), dtype=np.uint8)
    ok = np.isfinite(points).all(axis=1)
    ok[ok] = points[ok, 2] <= max_depth
    if arm_3d is not None:
        arm = np.asarray(arm_3d, dtype=np.float64).reshape(-1, 3)
        arm = arm[np.isfinite(arm).all(axis=1)]
        if len(arm):
            ok[ok] = _polyline_distance(points[ok], arm) > arm_radius
    if goal_3d is None:
        roles[ok] = Role.TARGET
    else:
        near_goal = np.linalg.norm(points - np.asarray(goal_3d, dtype=np.float64), axis=1)
        roles[ok & (near_goal <= target_radius)] = Role.TARGET
    if waypoints_3d is not None and len(waypoints_3d):
        wp = np.asarray(waypoints_3d, dtype=np.float64).reshape(-1, 3)
        near_wp = np.linalg.norm(points[:, None] - wp[None], axis=2).min(axis=1)
        roles[ok & (near_wp <= waypoint_radius)] = Role.WAYPOINT
    return roles


def scene_features(
    left_rgb: np.ndarray,
    right_rgb: np.ndarray,
    stereo: StereoCalibration,
    *,
    masks: dict[str, np.ndarray] | None = None,
    max_dy: float = 1.5,
    **role_options: object,
) -> tuple[dict[str, Features], np.ndarray]:
    """Both cameras' features with roles, and the 3-D points (n_left, 3) of the left ones.

    Left and right SIFT features are matched along the epipolar line and triangulated; roles
    follow :func:`assign_roles` (``role_options`` are its keywords: goal_3d, waypoints_3d, ...).
    Features without a stereo partner are BACKGROUND and have NaN 3-D points. ``max_dy`` is
    in reference pixels, scaled to the left camera's rectified pixels (``vision.units``).
    """
    masks = masks or {}
    max_dy = rectified_px(max_dy, stereo.left)
    # SIFT releases the GIL: the right camera's runs on a thread while the left's runs here
    with ThreadPoolExecutor(1) as pool:
        right = pool.submit(extract_features, right_rgb, stereo.right, mask=masks.get("right"))
        lp, ld, _ = extract_features(left_rgb, stereo.left, mask=masks.get("left"))
        rp, rd, _ = right.result()
    i, j = stereo_match(lp, ld, rp, rd, stereo, max_dy=max_dy)
    points_3d = np.full((len(lp), 3), np.nan)
    points_3d[i] = triangulate(lp[i], rp[j], stereo)[0]
    left_roles = assign_roles(points_3d, **role_options)  # type: ignore[arg-type]
    right_roles = np.full(len(rp), int(Role.BACKGROUND), dtype=np.uint8)
    right_roles[j] = left_roles[i]
    features = {
        "left": Features(lp, ld, left_roles),
        "right": Features(rp, rd, right_roles),
    }
    return features, points_3d
