"""Log the data model (rig, template) into a rerun recording; pure objects in, entities out."""

from __future__ import annotations

import numpy as np
import rerun as rr

from tpi_logs.template import Calibration, Role, StereoCalibration, Template
from tpi_logs.viewer.layout import (
    PLAN_COLOURS,
    ROLE_COLOURS,
    camera_entity,
    marker_colour,
    set_step_time,
)

_ROLE_NAMES = {int(role): role.name.lower() for role in Role}
IMAGE_PLANE_M = 0.05
"""Distance of the drawn image plane from the optical centre in the 3-D view, metres."""


def points(positions: np.ndarray, **kwargs: object) -> rr.Points2D | rr.Points3D:
    """Points2D or Points3D, whichever the last axis of ``positions`` asks for."""
    positions = np.asarray(positions, dtype=np.float64)
    kind = rr.Points3D if positions.shape[-1] == 3 else rr.Points2D
    return kind(positions.reshape(-1, positions.shape[-1]), **kwargs)


def strips(lines: list[np.ndarray], **kwargs: object) -> rr.LineStrips2D | rr.LineStrips3D:
    """LineStrips2D or LineStrips3D for a list of (n, d) polylines, by their d."""
    dim = lines[0].shape[-1] if lines else 2
    kind = rr.LineStrips3D if dim == 3 else rr.LineStrips2D
    return kind([np.asarray(line, dtype=np.float64) for line in lines], **kwargs)


def log_camera(
    rec: rr.RecordingStream,
    camera: str,
    calibration: Calibration,
    *,
    rectified: bool,
    static: bool = True,
) -> None:
    """The camera's pose in the left optical frame and its pinhole (``K`` raw, ``P`` rectified).

    The right camera sits at ``x = -P[0, 3] / P[0, 0]`` (the baseline); rerun has no lens
    distortion model, so a raw image is shown with the pinhole of ``K`` and ``D`` is ignored.
    """
    P = np.asarray(calibration.P, dtype=np.float64).reshape(3, 4)
    intrinsics = P[:, :3] if rectified else np.asarray(calibration.K, dtype=np.float64)
    x = -P[0, 3] / P[0, 0] if P[0, 0] else 0.0
    entity = camera_entity(camera)
    rec.log(entity, rr.Transform3D(translation=[x, 0.0, 0.0]), static=static)
    rec.log(
        entity,
        rr.Pinhole(
            image_from_camera=intrinsics.reshape(3, 3),
            resolution=[calibration.width, calibration.height],
            camera_xyz=rr.ViewCoordinates.RDF,
            image_plane_distance=IMAGE_PLANE_M,
        ),
        static=static,
    )


def log_rig(rec: rr.RecordingStream, stereo: StereoCalibration, *, rectified: bool) -> None:
    """Both cameras of the rig and the world's axes (the left optical frame: x right, y down)."""
    rec.log("world", rr.ViewCoordinates.RDF, static=True)
    log_camera(rec, "left", stereo.left, rectified=rectified)
    log_camera(rec, "right", stereo.right, rectified=rectified)


def log_template(rec: rr.RecordingStream, template: Template, *, rig: bool = False) -> None:
    """A template: its paths per camera and in 3-D, its features by role, step by step.

    Static: ``template/<camera>/path/<marker>`` (rectified px), ``template/<camera>/features``,
    ``world/template/path/<marker>``, start, waypoints, obstacles. On the timelines (``frame`` =
    step index, ``stamp`` = the template's stamps): ``template/<camera>/step`` and
    ``world/template/step`` (the markers at that step) and ``metrics/reprojection_error/<marker>``.
    With ``rig`` the rectified rig is logged too (for a template viewed without its log).
    """
    if rig:
        log_rig(rec, template.scene.calibration, rectified=True)
    names = list(template.marker_names)
    colours = [marker_colour(n) for n in names]
    scene = template.scene
    for camera, path in template.paths.items():
        root = f"template/{camera}"
        _log_marker_paths(rec, f"{root}/path", path, names)
        features = scene.features.get(camera)
        if features is not None and len(features):
            rec.log(f"{root}/features", _role_points(features.points, features.roles), static=True)
        if camera in scene.start:
            rec.log(
                f"{root}/start",
                points(scene.start[camera], colors=colours, labels=names, radii=3.0),
                static=True,
            )
        if len(scene.waypoints.get(camera, ())):
            rec.log(
                f"{root}/waypoints",
                points(
                    scene.waypoints[camera],
                    radii=scene.waypoint_tolerance_px,
                    colors=PLAN_COLOURS["waypoints"],
                ),
                static=True,
            )
    _log_marker_paths(rec, "world/template/path", template.path_3d, names)
    rec.log(
        "world/template/start",
        points(scene.start_3d, colors=colours, labels=names, radii=0.004),
        static=True,
    )
    log_waypoints_3d(rec, "world/template", scene.waypoints_3d, scene.obstacles_3d)
    for step, stamp in enumerate(template.stamps):
        set_step_time(rec, step, int(stamp))
        for camera, path in template.paths.items():
            rec.log(
                f"template/{camera}/step",
                points(path[step], colors=colours, labels=names, radii=2.5),
            )
        rec.log(
            "world/template/step",
            points(template.path_3d[step], colors=colours, labels=names, radii=0.005),
        )
        for name, error in zip(names, template.reprojection_error[step], strict=True):
            rec.log(f"metrics/reprojection_error/{name}", rr.Scalars(float(error)))


def log_waypoints_3d(
    rec: rr.RecordingStream, root: str, waypoints: np.ndarray, obstacles: np.ndarray
) -> None:
    """Waypoints as points and obstacles (x, y, z, r) as spheres, static, under ``root``."""
    if len(waypoints):
        rec.log(
            f"{root}/waypoints",
            points(waypoints, colors=PLAN_COLOURS["waypoints"], radii=0.006),
            static=True,
        )
    if len(obstacles):
        obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 4)
        rec.log(
            f"{root}/obstacles",
            rr.Ellipsoids3D(
                centers=obstacles[:, :3],
                half_sizes=np.repeat(obstacles[:, 3:], 3, axis=1),
                colors=PLAN_COLOURS["obstacles"],
                fill_mode=rr.components.FillMode.Solid,
            ),
            static=True,
        )


def _log_marker_paths(
    rec: rr.RecordingStream, root: str, path: np.ndarray, names: list[str]
) -> None:
    """One static line strip per marker of a (p, m, d) path, at ``<root>/<marker>``."""
    path = np.asarray(path, dtype=np.float64)
    for index, name in enumerate(names):
        rec.log(f"{root}/{name}", strips([path[:, index]], colors=marker_colour(name)), static=True)


def _role_points(positions: np.ndarray, roles: np.ndarray) -> rr.Points2D | rr.Points3D:
    """Scene features coloured and labelled by their ``Role``."""
    roles = np.asarray(roles, dtype=np.int64)
    colours = np.array([ROLE_COLOURS.get(int(r), (255, 255, 255)) for r in roles], np.uint8)
    labels = [_ROLE_NAMES.get(int(r), str(r)) for r in roles]
    return points(
        positions, colors=colours.reshape(-1, 3), labels=labels, radii=2.0, show_labels=False
    )
