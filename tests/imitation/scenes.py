"""Scene builders for the correspondence, selection and fusion tests: known maps, known truth.

A task scene is made from a template scene by moving its feature points and start markers with a
known 2-D map (similarity or affine) plus pixel noise; descriptors are re-noised so matching is
not trivially exact. Nothing here is mocked: the scenes are the real dataclasses of the project.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from tpi_logs.template import (
    CAMERAS,
    MARKERS,
    Calibration,
    Features,
    Labels,
    Provenance,
    Role,
    Scene,
    StereoCalibration,
    Template,
)
from tpi_logs.vision.stereo import project

WIDTH, HEIGHT = 320, 240


def calibration() -> StereoCalibration:
    """A rectified 320×240 stereo pair, f = 250 px, baseline 6.8 cm."""
    K = np.array([[250.0, 0, 160], [0, 250.0, 120], [0, 0, 1]])
    P = np.hstack([K, np.zeros((3, 1))])
    right_P = P.copy()
    right_P[0, 3] = -250.0 * 0.068

    def cal(p: np.ndarray, frame: str) -> Calibration:
        return Calibration(WIDTH, HEIGHT, K, np.zeros(5), np.eye(3), p, frame_id=frame)

    return StereoCalibration(cal(P, "left"), cal(right_P, "right"))


def similarity(angle_deg: float, scale: float, shift: tuple[float, float]) -> np.ndarray:
    """2×3 matrix of a rotation about the image centre, a scaling and a shift."""
    a = np.deg2rad(angle_deg)
    R = scale * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    c = np.array([WIDTH / 2, HEIGHT / 2])
    return np.hstack([R, (c - R @ c + np.asarray(shift))[:, None]])


def apply(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (n, 2) through a 2×3 map."""
    return points @ matrix[:, :2].T + matrix[:, 2]


def template_scene(
    rng: np.random.Generator,
    *,
    targets: int = 30,
    waypoints: int = 0,
    background: int = 20,
) -> Scene:
    """A template scene: target features in the right half, waypoint features mid-image,
    background features anywhere; the arm at rest on the left (shoulder, elbow, wrist, hand)."""
    pts = [
        rng.uniform([200, 60], [300, 180], (targets, 2)),
        rng.uniform([130, 40], [180, 90], (waypoints, 2)),
        rng.uniform([5, 5], [315, 235], (background, 2)),
    ]
    roles = np.concatenate(
        [
            np.full(targets, Role.TARGET),
            np.full(waypoints, Role.WAYPOINT),
            np.full(background, Role.BACKGROUND),
        ]
    ).astype(np.uint8)
    points = np.concatenate(pts)
    n = len(points)
    start = np.array([[30.0, 40.0], [50.0, 110.0], [70.0, 160.0], [90.0, 190.0]])
    features = {}
    starts = {}
    for c, camera in enumerate(CAMERAS):
        shift = np.array([-12.0 * c, 0.0])  # the right camera sees everything further left
        desc = rng.uniform(0, 1, (n, 128)).astype(np.float32)
        features[camera] = Features(points + shift, desc, roles.copy())
        starts[camera] = start + shift
    return Scene(calibration(), features, starts, start_3d=np.zeros((4, 3)))


def task_scene(
    template: Scene,
    rng: np.random.Generator,
    *,
    feature_map: np.ndarray,
    start_map: np.ndarray | None = None,
    background_map: np.ndarray | None = None,
    noise_px: float = 0.3,
    descriptor_noise: float = 0.05,
    outliers: int = 0,
    drop: float = 0.0,
    role_maps: dict[Role, np.ndarray] | None = None,
) -> Scene:
    """The template scene seen after known maps: ``feature_map`` for steering features (or one map
    per role in ``role_maps``), ``start_map`` for the arm at rest (default: unmoved),
    ``background_map`` for background (default: a large unrelated shift). ``outliers`` target
    features are moved far off their mapped place (wrong but well-matching); a ``drop`` share of
    features is removed and the order shuffled."""
    features = {}
    starts = {}
    for camera in CAMERAS:
        f = template.features[camera]
        moved = np.empty_like(f.points)
        maps: dict[int, np.ndarray] = {
            int(Role.TARGET): feature_map,
            int(Role.WAYPOINT): feature_map,
        }
        maps.update({int(r): m for r, m in (role_maps or {}).items()})
        maps[int(Role.BACKGROUND)] = (
            background_map if background_map is not None else similarity(0, 1, (-60, 35))
        )
        for role, matrix in maps.items():
            sel = f.roles == role
            moved[sel] = apply(matrix, f.points[sel])
        moved += rng.normal(0, noise_px, moved.shape)
        desc = f.descriptors + rng.normal(0, descriptor_noise, f.descriptors.shape).astype(
            np.float32
        )
        target_rows = np.flatnonzero(f.roles == Role.TARGET)
        moved[target_rows[:outliers]] += rng.choice([-1, 1], (outliers, 2)) * rng.uniform(
            25, 60, (outliers, 2)
        )
        keep = np.flatnonzero(rng.uniform(size=len(f)) >= drop)
        order = rng.permutation(keep)
        features[camera] = Features(moved[order], desc[order], f.roles[order].copy())
        start = template.start[camera]
        starts[camera] = apply(start_map, start) if start_map is not None else start.copy()
    return Scene(template.calibration, features, starts, start_3d=template.start_3d.copy())


def stereo_scene(
    points_3d: np.ndarray,
    roles: np.ndarray,
    descriptors: np.ndarray,
    start_3d: np.ndarray,
    rng: np.random.Generator,
    *,
    descriptor_noise: float = 0.05,
) -> Scene:
    """A scene whose features and start markers are the projections of known 3-D points; the
    two cameras see the same physical features with slightly different descriptors."""
    cal = calibration()
    features, starts = {}, {}
    for camera in CAMERAS:
        c = getattr(cal, camera)
        desc = descriptors + rng.normal(0, descriptor_noise, descriptors.shape)
        order = rng.permutation(len(points_3d))
        features[camera] = Features(
            project(points_3d, c)[order], desc[order].astype(np.float32), roles[order].copy()
        )
        starts[camera] = project(start_3d, c)
    return Scene(cal, features, starts, start_3d=np.asarray(start_3d, dtype=np.float64))


def rigid(angle_deg: float, shift: tuple[float, float, float], centre: np.ndarray) -> Callable:
    """A rotation about the camera's y axis through ``centre`` followed by a shift (metres)."""
    a = np.deg2rad(angle_deg)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    return lambda x: (np.asarray(x) - centre) @ R.T + centre + np.asarray(shift)


def template_of(scene: Scene, experiment: int, subject: int = 1, steps: int = 40) -> Template:
    """A template on ``scene``: the hand goes straight from rest to the targets' centroid."""
    s = np.linspace(0.0, 1.0, steps)[:, None]
    paths = {}
    for camera in CAMERAS:
        f = scene.features[camera]
        goal = f.points[f.roles == Role.TARGET].mean(0)
        start = scene.start[camera]
        hand = start[-1] + s * (goal - start[-1])
        paths[camera] = np.concatenate([np.repeat(start[None, :-1], steps, 0), hand[:, None]], 1)
    stamps = np.arange(steps, dtype=np.int64) * 50_000_000
    provenance = Provenance(f"exp{experiment}-s{subject}.mcap", (), 0, int(stamps[-1]), "")
    return Template(
        scene=scene,
        labels=Labels(experiment, subject),
        provenance=provenance,
        marker_names=MARKERS,
        stamps=stamps,
        paths=paths,
        path_3d=np.zeros((steps, len(MARKERS), 3)),
        reprojection_error=np.zeros((steps, len(MARKERS))),
        id=f"e{experiment}s{subject}",
    )
