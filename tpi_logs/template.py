"""The data a demonstration or a task scene is reduced to: calibration, scene features, paths.

These dataclasses are what ingest produces, the store keeps and the planner reads. Image
coordinates are *undistorted, rectified* pixels of the camera's projection matrix ``P``; 3-D
coordinates are metres in the left camera's optical frame (x right, y down, z forward).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

CAMERAS: tuple[str, str] = ("left", "right")
MARKERS: tuple[str, ...] = ("shoulder", "elbow", "wrist", "hand")
"""Tracked markers on the demonstrator's left arm, proximal to distal; ``hand`` is the path."""
MARKER_RGB: dict[str, tuple[int, int, int]] = {
    "shoulder": (220, 40, 40),
    "elbow": (40, 190, 60),
    "wrist": (235, 215, 40),
    "hand": (220, 40, 210),
}
"""The markers' colours in the sample world; the default colour classes and overlays use them."""


def hand_index(marker_names: Sequence[str]) -> int:
    """Index of the path marker: ``hand``, else the last (most distal) marker."""
    names = tuple(marker_names)
    return names.index("hand") if "hand" in names else len(names) - 1


class Role(IntEnum):
    """What a scene feature is for. Background features never steer the warp (paper, III)."""

    TARGET = 0
    START = 1
    WAYPOINT = 2
    BACKGROUND = 3
    OBSTACLE = 4


@dataclass(frozen=True)
class Labels:
    """Which demonstration a log holds: experiment 1-5, subject, trial."""

    experiment: int
    subject: int
    trial: int = 1


@dataclass(frozen=True)
class Calibration:
    """One camera's calibration, as in ``sensor_msgs/msg/CameraInfo``."""

    width: int
    height: int
    K: np.ndarray  # (3, 3) intrinsics of the raw (distorted) image
    D: np.ndarray  # (n,) distortion coefficients of ``distortion_model``
    R: np.ndarray  # (3, 3) rectification rotation
    P: np.ndarray  # (3, 4) projection of the rectified image; P[0, 3] = -fx * baseline (right)
    distortion_model: str = "plumb_bob"
    frame_id: str = ""


@dataclass(frozen=True)
class StereoCalibration:
    """The calibrated stereo pair."""

    left: Calibration
    right: Calibration

    def camera(self, name: str) -> Calibration:
        """The calibration of camera ``name`` (``left`` or ``right``)."""
        if name not in CAMERAS:
            raise KeyError(f"no camera {name!r} (cameras: {', '.join(CAMERAS)})")
        return getattr(self, name)

    @property
    def cameras(self) -> dict[str, Calibration]:
        """``{"left": left, "right": right}``."""
        return {name: getattr(self, name) for name in CAMERAS}

    @property
    def baseline(self) -> float:
        """Distance between the two optical centres in metres, from the right ``P``."""
        return float(-self.right.P[0, 3] / self.right.P[0, 0])


@dataclass
class Features:
    """Scene features seen by one camera: keypoint positions, descriptors and roles."""

    points: np.ndarray  # (n, 2) float64, undistorted pixels
    descriptors: np.ndarray  # (n, L) float32 (SIFT: L = 128)
    roles: np.ndarray  # (n,) uint8, values of ``Role``

    def __len__(self) -> int:
        return len(self.points)

    def with_role(self, *roles: Role) -> Features:
        """The subset whose role is one of ``roles``."""
        keep = np.isin(self.roles, [int(r) for r in roles])
        return Features(self.points[keep], self.descriptors[keep], self.roles[keep])


@dataclass
class Scene:
    """What is observable of a scene before any motion: the template's or the task's features."""

    calibration: StereoCalibration
    features: dict[str, Features]  # per camera
    start: dict[str, np.ndarray]  # per camera: (m, 2) marker positions at rest, undistorted px
    start_3d: np.ndarray  # (m, 3) the same markers triangulated, metres
    waypoints: dict[str, np.ndarray] = field(default_factory=dict)  # per camera: (w, 2) px
    waypoints_3d: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (w, 3) metres
    waypoint_tolerance_px: float = 3.0
    obstacles_3d: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # (o, 4) x y z r


@dataclass(frozen=True)
class Provenance:
    """Where a template came from."""

    source: str  # path of the log file or bag directory
    topics: tuple[str, ...]  # topics read
    t_start: int  # ns, first message used
    t_end: int  # ns, last message used
    content_hash: str  # sha256 of the log content and the ingest settings: the identity


@dataclass
class Template:
    """One recorded demonstration reduced to what the planner needs (paper, III)."""

    scene: Scene
    labels: Labels
    provenance: Provenance
    marker_names: tuple[str, ...]
    stamps: np.ndarray  # (p,) int64 ns, header stamps of the left frames
    paths: dict[str, np.ndarray]  # per camera: (p, m, 2) float64 undistorted px, smoothed
    path_3d: np.ndarray  # (p, m, 3) metres, left optical frame
    reprojection_error: np.ndarray  # (p, m) px, mean over both cameras
    id: str = ""  # short id in the store; the content hash's prefix

    @property
    def duration(self) -> float:
        """Seconds from the first to the last step."""
        return float(self.stamps[-1] - self.stamps[0]) * 1e-9
