"""Builders of the project's dataclasses for tests: calibrations, scenes and templates.

Nothing here is mocked: every object is a real ``Calibration``, ``Scene`` or ``Template``.

Calibrations: ``camera`` (one distorted camera, the vision tests' convention), ``rectified_pair``
(f = 250 px, no distortion), ``distorted_pair`` (f = 300 px, barrel distortion).
Scenes: ``template_scene`` and ``task_scene`` (a task made from a template scene by known 2-D maps
plus noise), ``stereo_scene`` (projections of known 3-D points).
Templates: ``template_of`` (a straight reach on a given scene), ``reach_template`` (a small
straight reach of four markers seen by both cameras), ``random_template`` (random arrays of
realistic shapes, for store round trips).
"""

from __future__ import annotations

import hashlib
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

# -- calibrations --------------------------------------------------------------------------------


def camera(D: list[float], tx: float = 0.0, fp: float = 190.0) -> Calibration:
    """A 320x240 camera with raw intrinsics K, distortion D and the shared rectified P."""
    K = np.array([[205.0, 0.0, 161.3], [0.0, 204.2, 119.2], [0.0, 0.0, 1.0]])
    P = np.array([[fp, 0.0, 160.0, -fp * tx], [0.0, fp, 120.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    return Calibration(320, 240, K, np.array(D, float), np.eye(3), P)


def rectified_pair() -> StereoCalibration:
    """A rectified 320×240 stereo pair, f = 250 px, baseline 6.8 cm."""
    K = np.array([[250.0, 0, 160], [0, 250.0, 120], [0, 0, 1]])
    P = np.hstack([K, np.zeros((3, 1))])
    right_P = P.copy()
    right_P[0, 3] = -250.0 * 0.068

    def cal(p: np.ndarray, frame: str) -> Calibration:
        return Calibration(WIDTH, HEIGHT, K, np.zeros(5), np.eye(3), p, frame_id=frame)

    return StereoCalibration(cal(P, "left"), cal(right_P, "right"))


def distorted_pair(baseline: float = 0.068) -> StereoCalibration:
    """A 320×240 stereo pair, f = 300 px, barrel distortion, optical frame ids."""
    K = np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])
    D = np.array([-0.2, 0.05, 0, 0, 0])
    P_left = np.hstack([K, np.zeros((3, 1))])
    P_right = P_left.copy()
    P_right[0, 3] = -300.0 * baseline
    left = Calibration(320, 240, K, D, np.eye(3), P_left, frame_id="stereo_left_optical")
    right = Calibration(320, 240, K, D, np.eye(3), P_right, frame_id="stereo_right_optical")
    return StereoCalibration(left, right)


# -- scenes --------------------------------------------------------------------------------------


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
    return Scene(rectified_pair(), features, starts, start_3d=np.zeros((4, 3)))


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
    cal = rectified_pair()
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


# -- templates -----------------------------------------------------------------------------------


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


def reach_template(steps: int = 12, t0: int = 1_700_000_000_000_000_000) -> Template:
    """A small straight reach of four markers, seen by both cameras."""
    rng = np.random.default_rng(1)
    s = np.linspace(0.0, 1.0, steps)
    offsets = np.array([[-0.15, -0.05, 0.0], [-0.1, 0.0, 0.0], [-0.05, 0.0, 0.0], [0, 0, 0]])
    hand = np.stack([0.05 * s - 0.02, 0.02 * s, 0.4 + 0.02 * s], axis=1)
    path_3d = hand[:, None, :] + offsets[None, :, :]
    stereo = distorted_pair()
    paths = {}
    for camera, calib in (("left", stereo.left), ("right", stereo.right)):
        X = np.concatenate([path_3d, np.ones((*path_3d.shape[:2], 1))], axis=2)
        x = X @ calib.P.T
        paths[camera] = x[..., :2] / x[..., 2:]
    features = Features(
        rng.uniform(0, 320, (6, 2)),
        rng.normal(size=(6, 128)).astype(np.float32),
        np.array(
            [Role.TARGET, Role.TARGET, Role.START, Role.WAYPOINT, Role.BACKGROUND, Role.OBSTACLE],
            dtype=np.uint8,
        ),
    )
    scene = Scene(
        stereo,
        {"left": features, "right": features},
        {c: p[0] for c, p in paths.items()},
        path_3d[0],
        waypoints_3d=np.array([[0.0, 0.01, 0.41]]),
        obstacles_3d=np.array([[0.01, 0.0, 0.42, 0.01]]),
    )
    stamps = t0 + 50_000_000 * np.arange(steps, dtype=np.int64)
    return Template(
        scene=scene,
        labels=Labels(1, 2, 1),
        provenance=Provenance(
            "mem", ("/stereo/left/image_raw",), int(stamps[0]), int(stamps[-1]), "ab" * 32
        ),
        marker_names=MARKERS,
        stamps=stamps,
        paths=paths,
        path_3d=path_3d,
        reprojection_error=np.full((steps, 4), 0.1),
        id="abababababab",
    )


def _random_camera(rng: np.random.Generator, tx: float) -> Calibration:
    fx = float(rng.uniform(250, 300))
    K = np.array([[fx, 0, 160.0], [0, fx, 120.0], [0, 0, 1]])
    P = np.hstack([K, [[tx * fx], [0.0], [0.0]]])
    return Calibration(320, 240, K, rng.normal(0, 0.05, 5), np.eye(3), P, frame_id="cam")


def _random_features(rng: np.random.Generator, n: int) -> Features:
    return Features(
        points=rng.uniform(0, 320, (n, 2)),
        descriptors=rng.uniform(0, 255, (n, 128)).astype(np.float32),
        roles=rng.choice(np.array([int(r) for r in Role], dtype=np.uint8), n),
    )


def random_template(
    seed: int,
    *,
    experiment: int = 1,
    subject: int = 1,
    trial: int = 1,
    content_hash: str | None = None,
    steps: int | None = None,
) -> Template:
    """A template whose arrays are drawn from ``seed``; its hash is the seed's sha256 by default."""
    rng = np.random.default_rng(seed)
    p = steps if steps is not None else int(rng.integers(60, 81))
    m = len(MARKERS)
    waypoints = int(rng.integers(0, 2))
    scene = Scene(
        calibration=StereoCalibration(_random_camera(rng, 0.0), _random_camera(rng, -0.12)),
        features={c: _random_features(rng, int(rng.integers(45, 56))) for c in ("left", "right")},
        start={c: rng.uniform(0, 320, (m, 2)) for c in ("left", "right")},
        start_3d=rng.normal(0, 0.3, (m, 3)),
        waypoints={c: rng.uniform(0, 320, (waypoints, 2)) for c in ("left", "right")},
        waypoints_3d=rng.normal(0, 0.3, (waypoints, 3)),
        waypoint_tolerance_px=float(rng.uniform(2, 4)),
        obstacles_3d=rng.normal(0, 0.3, (int(rng.integers(0, 3)), 4)),
    )
    reprojection = rng.uniform(0, 1.5, (p, m))
    reprojection[rng.integers(p), rng.integers(m)] = np.nan  # an occluded step
    t0 = int(rng.integers(1_700_000_000, 1_800_000_000)) * 10**9
    stamps = t0 + np.arange(p, dtype=np.int64) * 50_000_000
    return Template(
        scene=scene,
        labels=Labels(experiment, subject, trial),
        provenance=Provenance(
            source=f"/data/demo_{seed}.mcap",
            topics=("/stereo/left/image_raw", "/stereo/right/image_raw", "/tpi/demo_info"),
            t_start=int(stamps[0]),
            t_end=int(stamps[-1]),
            content_hash=content_hash or hashlib.sha256(f"demo {seed}".encode()).hexdigest(),
        ),
        marker_names=MARKERS,
        stamps=stamps,
        paths={c: rng.uniform(0, 320, (p, m, 2)) for c in ("left", "right")},
        path_3d=rng.normal(0, 0.3, (p, m, 3)),
        reprojection_error=reprojection,
    )
