"""The scene at rest → ``Scene``: SIFT features with roles, start markers, waypoints, obstacles.

The waypoint of a scene is the black patch (experiment 5) found in both rest images, or the
waypoints a log gives on ``/tpi/waypoints`` (those win: they are explicit). A patch becomes one
waypoint at its centre on the table, with a pixel tolerance of its radius.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tpi_logs.ingest.notes import Note
from tpi_logs.template import CAMERAS, Features, Scene, StereoCalibration
from tpi_logs.vision.features import scene_features
from tpi_logs.vision.markers import detect_patch
from tpi_logs.vision.stereo import project, triangulate
from tpi_logs.vision.undistort import undistort_points
from tpi_logs.vision.units import rectified_px

_NO_FEATURES = Features(np.zeros((0, 2)), np.zeros((0, 128), np.float32), np.zeros(0, np.uint8))


def _points(msg_points: Any) -> np.ndarray:
    return np.array([[p.x, p.y, p.z] for p in msg_points], dtype=np.float64).reshape(-1, 3)


def given_waypoints(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints ``(w, 3)`` and obstacles ``(o, 4)`` (x y z r) of a ``Waypoints`` message."""
    obstacles = _points(msg.obstacle_centres)
    radii = np.asarray(msg.obstacle_radii, dtype=np.float64).reshape(-1, 1)
    return _points(msg.points), np.hstack([obstacles, radii[: len(obstacles)]])


def patch_waypoint(
    images: dict[str, np.ndarray], calibration: StereoCalibration
) -> tuple[dict[str, np.ndarray], np.ndarray, float] | None:
    """The black patch seen by both cameras: per-camera px ``(1, 2)``, 3-D ``(1, 3)``, radius px."""
    cals = calibration.cameras
    patches = {c: detect_patch(images[c]) for c in CAMERAS}
    if any(p is None for p in patches.values()):
        return None
    px = {c: undistort_points(patches[c].centre.reshape(1, 2), cals[c]) for c in CAMERAS}  # type: ignore[union-attr]
    point, _ = triangulate(px["left"], px["right"], calibration)
    rows = rectified_px(3.0, cals["left"])  # reference px
    if abs(px["left"][0, 1] - px["right"][0, 1]) > rows or not np.isfinite(point).all():
        return None  # two different dark blobs, not one patch seen twice
    radius = float(np.mean([p.diameter for p in patches.values()])) / 2  # type: ignore[union-attr]
    return px, point, radius


def scene_of(
    images: dict[str, np.ndarray],
    calibration: StereoCalibration,
    start: dict[str, np.ndarray],
    start_3d: np.ndarray,
    *,
    goal_3d: np.ndarray | None = None,
    waypoints_msg: Any | None = None,
) -> tuple[Scene, list[Note]]:
    """The ``Scene`` of the rest images (raw RGB per camera, may be empty) and the rest markers.

    ``goal_3d`` (where the demonstrated hand ends) makes features near it TARGET; without it
    (a task) every scene feature off the arm and in the workspace is a TARGET candidate.
    """
    warnings: list[Note] = []
    cals = calibration.cameras
    waypoints: dict[str, np.ndarray] = {}
    waypoints_3d = np.zeros((0, 3))
    obstacles_3d = np.zeros((0, 4))
    # the default tolerance is in reference px (vision.units)
    tolerance = rectified_px(Scene.waypoint_tolerance_px, calibration.left)
    if waypoints_msg is not None:
        waypoints_3d, obstacles_3d = given_waypoints(waypoints_msg)
        waypoints = {c: project(waypoints_3d, cals[c]) for c in CAMERAS}
    elif images:
        found = patch_waypoint(images, calibration)
        if found is not None:
            waypoints, waypoints_3d, tolerance = found
    if images:
        features, _ = scene_features(
            images["left"],
            images["right"],
            calibration,
            goal_3d=goal_3d,
            waypoints_3d=waypoints_3d,
            arm_3d=start_3d,
        )
    else:
        features = {c: _NO_FEATURES for c in CAMERAS}
        text = "no camera images: the scene has no features (markers from a tracker)"
        warnings.append(Note("no camera images (no scene features)", text, None))
    scene = Scene(
        calibration=calibration,
        features=features,
        start=start,
        start_3d=start_3d,
        waypoints=waypoints,
        waypoints_3d=waypoints_3d,
        waypoint_tolerance_px=tolerance,
        obstacles_3d=obstacles_3d,
    )
    return scene, warnings
