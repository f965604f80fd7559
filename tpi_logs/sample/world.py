"""The synthetic world of the paper's five grasping experiments: rig, scene, demonstrator's arm.

Pure geometry and kinematics, deterministic from ``(seed, experiment, subject)``. The table frame
``W`` has its origin on the table surface below the rig, X to the robot's right, Y away from the
robot, Z up; everything a :class:`Demonstration` exposes is in the left camera's optical frame.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from tpi_logs.errors import InvalidArgumentError
from tpi_logs.template import Calibration, StereoCalibration

EXPERIMENTS: tuple[int, ...] = (1, 2, 3, 4, 5)
SUBJECTS: int = 15
RATE_HZ: float = 20.0
"""The frame rate of the sample logs (``make_demonstration(rate_hz=...)`` renders others)."""
FRAME_NS: int = 50_000_000
WIDTH, HEIGHT = 320, 240
BASELINE = 0.068  # m, like the iCub's eyes
RIG_HEIGHT = 0.28  # m above the table
RIG_PITCH = np.deg2rad(38.0)  # downwards
WALL_Y = 1.45  # m, the textured background poster far behind the table
TABLE_X = (-0.70, 0.70)
TABLE_Y = (0.02, 0.80)
REST_S = 0.4  # s of rest before the motion (the task scene)
HOLD_S = 0.3  # s of hold at the object
TASK_S = 1.0  # s, length of a task log
EPOCH_NS = 1_700_000_000_000_000_000  # deterministic start of every log's clock
MARKER_RADIUS = 0.014  # m, physical radius of a marker disc
SHOULDER = np.array([0.27, 0.66, 0.14])  # W, the demonstrator's left shoulder (sits opposite)
ELBOW_POLE = np.array([0.9, 0.0, -1.0])  # W, where elbows point: down and out to the side
LINK_RADIUS = (0.045, 0.035, 0.030)  # m: upper arm, forearm, hand (half widths as drawn)


def _rig_rotation() -> np.ndarray:
    """Rotation from the table frame into the cameras' optical frame (rows: camera axes in W)."""
    s, c = np.sin(RIG_PITCH), np.cos(RIG_PITCH)
    return np.array([[1.0, 0.0, 0.0], [0.0, -s, -c], [0.0, c, -s]])


R_CW = _rig_rotation()
C_LEFT = np.array([-BASELINE / 2, 0.0, RIG_HEIGHT])  # left optical centre in W


def to_camera(points_w: np.ndarray) -> np.ndarray:
    """Table-frame points (..., 3) into the left camera's optical frame."""
    return (np.asarray(points_w, float) - C_LEFT) @ R_CW.T


def to_table(points_c: np.ndarray) -> np.ndarray:
    """Left-camera points (..., 3) into the table frame."""
    return np.asarray(points_c, float) @ R_CW + C_LEFT


def _camera(fx: float, fy: float, cx: float, cy: float, D: list[float], frame: str, tx: float):
    """One camera of the parallel rig: raw K/D and the shared rectified projection P."""
    K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    fp = 190.0
    P = np.array([[fp, 0.0, 160.0, -fp * tx], [0.0, fp, 120.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    return Calibration(WIDTH, HEIGHT, K, np.array(D), np.eye(3), P, "plumb_bob", frame)


RIG = StereoCalibration(
    left=_camera(205.0, 204.2, 161.3, 119.2, [-0.26, 0.065, 4e-4, -3e-4, 0.0],
                 "stereo_left_optical", 0.0),
    right=_camera(203.1, 202.6, 158.7, 121.1, [-0.25, 0.060, -3e-4, 5e-4, 0.0],
                  "stereo_right_optical", BASELINE),
)  # fmt: skip


def _equidistant(cal: Calibration) -> Calibration:
    """The camera with a fisheye (equidistant, k1..k4) lens: the coefficients that bend rays as
    the plumb_bob lens ``cal.D`` does over the image (least squares over the radii it sees);
    the same K and P."""
    corners = np.array([[0, 0], [WIDTH, 0], [0, HEIGHT], [WIDTH, HEIGHT]], np.float64)
    r_max = np.max(np.linalg.norm((corners - cal.K[:2, 2]) / np.diag(cal.K)[:2], axis=1)) * 1.05
    r = np.linspace(1e-3, r_max, 400)
    k1, k2, _, _, k3 = cal.D
    r_d = r * (1 + k1 * r**2 + k2 * r**4 + k3 * r**6)
    theta = np.arctan(r)
    A = np.stack([theta**3, theta**5, theta**7, theta**9], axis=1)
    d = np.linalg.lstsq(A, r_d - theta, rcond=None)[0]
    return replace(cal, D=d, distortion_model="equidistant")


LENSES: dict[str, StereoCalibration] = {
    "plumb_bob": RIG,
    "equidistant": StereoCalibration(_equidistant(RIG.left), _equidistant(RIG.right)),
}
"""The rig with each lens model the sample renders (``make_demonstration(lens=...)``)."""


def project(points_c: np.ndarray, camera: str, calibration: StereoCalibration = RIG) -> np.ndarray:
    """Raw (distorted) pixels (..., 2) of left-camera points (..., 3) in ``camera``."""
    import cv2  # local: the world stays importable without OpenCV's start-up cost

    cal = calibration.camera(camera)
    pts = np.asarray(points_c, float).reshape(-1, 3)
    if camera == "right":
        pts = pts - [calibration.baseline, 0.0, 0.0]
    if cal.distortion_model == "equidistant":
        zero = np.zeros((1, 1, 3))
        px, _ = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), zero, zero, cal.K, cal.D)
    else:
        px, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cal.K, cal.D)
    return px.reshape(*np.shape(points_c)[:-1], 2)


@dataclass(frozen=True)
class Box:
    """An upright box on the table frame: centre of its base, size (x, y, z), yaw about Z."""

    base: np.ndarray  # (3,) W
    size: np.ndarray  # (3,)
    yaw: float

    def rotation(self) -> np.ndarray:
        """Box frame -> table frame."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Patch:
    """A flat rectangle painted on a horizontal surface: centre (W), size, yaw, RGB colour."""

    centre: np.ndarray  # (3,)
    size: np.ndarray  # (2,)
    yaw: float
    colour: tuple[int, int, int]


@dataclass(frozen=True)
class SceneGeometry:
    """The static scene in the table frame: target object, optional support box, strip, patch."""

    target: Box
    support: Box | None
    strip: Patch
    patch: Patch | None


@dataclass(frozen=True)
class Subject:
    """A demonstrator's habits: speed, path curvature, approach angle, tremor, arm shape."""

    index: int
    motion_s: float  # duration of the reach, s
    curvature: float  # lateral bulge of the path, fraction of its length
    lift: float  # m, extra height of the path's middle
    approach_deg: float  # deviation of the forearm from the strip's normal
    tremor_m: float  # amplitude of the hand tremor
    tremor_hz: np.ndarray  # (3,) frequencies
    tremor_phase: np.ndarray  # (3, 3)
    swivel_deg: float  # elbow swivel about the shoulder-wrist axis
    upper_arm: float  # m
    forearm: float  # m
    hand: float  # m, wrist marker to hand marker
    shoulder: np.ndarray  # (3,) W
    start_jitter: np.ndarray  # (3,) W offset of the rest position of the hand


@dataclass(frozen=True)
class Demonstration:
    """One recorded reach-and-grasp (or, with ``kind='task'``, the scene at rest) of the world."""

    experiment: int
    subject: int
    seed: int
    kind: str  # "demonstration" or "task"
    calibration: StereoCalibration
    scene: SceneGeometry
    stamps: np.ndarray  # (p,) int64 ns, left frames
    stamps_right: np.ndarray  # (p,) int64 ns, within 1 ms of the left ones
    markers: np.ndarray  # (p, 4, 3) true marker positions, left optical frame (MARKERS order)
    waypoint: np.ndarray  # (w, 3) the true waypoint the hand passes (exp 5), else (0, 3)
    grasp: np.ndarray  # (3,) where the hand marker ends, left optical frame
    rest_frames: int  # frames of rest before the motion starts
    rate_hz: float = RATE_HZ  # frames per second of both cameras

    @property
    def frames(self) -> int:
        """Number of stereo frames."""
        return len(self.stamps)

    def task(self, seconds: float = TASK_S) -> Demonstration:
        """The same scene with the arm at rest at its start: the task of (experiment, subject)."""
        n = round(seconds * self.rate_hz)
        rest = np.repeat(self.markers[:1], n, axis=0)
        left, right = _stamps(self.seed, self.experiment, self.subject, n, self.rate_hz)
        return replace(
            self, kind="task", stamps=left, stamps_right=right, markers=rest, rest_frames=n
        )


def _stamps(
    seed: int, experiment: int, subject: int, n: int, rate_hz: float = RATE_HZ
) -> tuple[np.ndarray, np.ndarray]:
    """Left and right header stamps of ``n`` frames: a fixed epoch per log, ``rate_hz`` (frame k
    at ``round(k * 1e9 / rate_hz)`` ns), right jitter."""
    epoch = EPOCH_NS + (experiment * 100 + subject) * 60_000_000_000
    left = epoch + np.round(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)
    jitter = np.random.default_rng([seed, experiment, subject, 7]).integers(-800_000, 800_001, n)
    return left, left + jitter


def _yaw(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_subject(subject: int, seed: int = 0) -> Subject:
    """The habits of subject ``subject`` (1-based), the same in every experiment."""
    rng = np.random.default_rng([seed, 0, subject])
    return Subject(
        index=subject,
        motion_s=float(rng.uniform(1.5, 3.1)),
        curvature=float(rng.uniform(-0.14, 0.14)),
        lift=float(rng.uniform(0.02, 0.06)),
        approach_deg=float(rng.uniform(-6.0, 6.0)),
        tremor_m=float(rng.uniform(0.0005, 0.002)),
        tremor_hz=rng.uniform(2.5, 6.0, 3),
        tremor_phase=rng.uniform(0, 2 * np.pi, (3, 3)),
        swivel_deg=float(rng.uniform(-15.0, 15.0)),
        upper_arm=float(rng.uniform(0.25, 0.30)),
        forearm=float(rng.uniform(0.23, 0.27)),
        hand=float(rng.uniform(0.065, 0.08)),
        shoulder=SHOULDER + rng.uniform(-0.015, 0.015, 3),
        start_jitter=np.append(rng.uniform(-0.02, 0.02, 2), 0.0),
    )


@dataclass(frozen=True)
class _Layout:
    """Where things are in an experiment (W): hand rest, target, approach direction."""

    start: np.ndarray
    target: Box
    support: Box | None
    approach: float  # angle of the approach direction in the table plane (0 = -X)
    patch: np.ndarray | None  # centre of the waypoint patch


def _layout(experiment: int, rng: np.random.Generator) -> _Layout:
    """The base scene of an experiment (Fig. 2) with small placement jitter."""
    jitter = np.append(rng.uniform(-0.01, 0.01, 2), 0.0)
    start = np.array([0.20, 0.45, 0.0])
    obj = np.array([-0.15, 0.31, 0.0]) + jitter
    size = np.array([0.12, 0.09, 0.05])
    yaw, approach, support, patch = 0.0, np.deg2rad(-15.0), None, None
    if experiment == 2:  # the whole scene rotated about a vertical axis
        pivot, turn = np.array([0.04, 0.40, 0.0]), np.deg2rad(-28.0)
        start = pivot + (start - pivot) @ _yaw(turn).T
        obj = pivot + (obj - pivot) @ _yaw(turn).T
        yaw, approach = turn, approach + turn
    elif experiment == 3:  # the object raised on a box: the path climbs
        support = Box(obj.copy(), np.array([0.16, 0.13, 0.10]), 0.0)
        obj = obj + _up(0.10)
    elif experiment == 4:  # object moved and turned, the strip with it
        obj = np.array([0.0, 0.25, 0.0]) + jitter
        yaw, approach = np.deg2rad(35.0), approach + np.deg2rad(-40.0)
    elif experiment == 5:  # a forced waypoint: the black patch between start and object
        patch = 0.5 * (start + obj) + np.array([0.0, 0.07, 0.0])
    return _Layout(start, Box(obj, size, yaw), support, approach, patch)


def _up(height: float) -> np.ndarray:
    return np.array([0.0, 0.0, height])


def _direction(angle: float) -> np.ndarray:
    return np.array([-np.cos(angle), -np.sin(angle), 0.0])


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """The minimum-jerk time law s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau**2)


def _hermite(points: np.ndarray, tangents: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Piecewise cubic Hermite curve through ``points`` with ``tangents``, chord-length knots."""
    from scipy.interpolate import CubicHermiteSpline

    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    spline = CubicHermiteSpline(knots, points, tangents * knots[-1], axis=0)
    return spline(u * knots[-1])


def _hand_path(
    sub: Subject,
    start: np.ndarray,
    grasp: np.ndarray,
    a: np.ndarray,
    waypoint: np.ndarray | None,
    s: np.ndarray,
) -> np.ndarray:
    """Hand positions along the reach for the time law ``s`` (0 at rest, 1 at the grasp)."""
    span = grasp - start
    flat = np.array([span[0], span[1], 0.0])
    lateral = np.cross([0.0, 0.0, 1.0], flat / np.linalg.norm(flat))
    if waypoint is not None:
        middle = waypoint
    else:
        middle = 0.5 * (start + grasp) + lateral * sub.curvature * np.linalg.norm(flat)
        middle = middle + _up(sub.lift + 0.5 * max(span[2], 0.0))
    points = np.stack([start, middle, grasp])
    t0 = flat / np.linalg.norm(flat) + _up(0.6)
    t2 = a - _up(0.25)
    t1 = (grasp - start) / np.linalg.norm(grasp - start)
    if waypoint is not None:
        t1 = t1 * [1.0, 1.0, 0.0]
    tangents = np.stack([t0 / np.linalg.norm(t0), t1 / np.linalg.norm(t1), t2 / np.linalg.norm(t2)])
    return _hermite(points, tangents, s)


def _elbow(shoulder: np.ndarray, wrist: np.ndarray, l1: float, l2: float, swivel: float):
    """Two-link IK: the elbow on the circle of solutions, pointing down and out, swivelled."""
    axis = wrist - shoulder
    d = np.linalg.norm(axis, axis=-1, keepdims=True)
    u = axis / d
    a1 = (l1**2 + d**2 - l2**2) / (2 * d)
    r = np.sqrt(np.clip(l1**2 - a1**2, 0.0, None))
    pole = ELBOW_POLE - np.sum(ELBOW_POLE * u, axis=-1, keepdims=True) * u
    pole = pole / np.linalg.norm(pole, axis=-1, keepdims=True)
    side = np.cross(u, pole)
    swung = np.cos(swivel) * pole + np.sin(swivel) * side
    return shoulder + a1 * u + r * swung


def make_demonstration(
    experiment: int,
    subject: int,
    seed: int = 0,
    rate_hz: float = RATE_HZ,
    lens: str = "plumb_bob",
) -> Demonstration:
    """The demonstration of ``subject`` (1-15) in ``experiment`` (1-5), deterministic from seed,
    sampled at ``rate_hz`` frames per second (the same motion in seconds at any rate), seen
    through ``lens`` (a key of ``LENSES``: the same scene and motion, other raw pixels)."""
    if lens not in LENSES:
        message = f"lens {lens!r}: must be one of {', '.join(LENSES)}"
        raise InvalidArgumentError(message, argument="lens")
    if not (np.isfinite(rate_hz) and 1.0 <= rate_hz <= 240.0):
        message = f"rate {rate_hz} Hz: must be between 1 and 240"
        raise InvalidArgumentError(message, argument="rate_hz")
    if experiment not in EXPERIMENTS:
        raise InvalidArgumentError(f"experiment {experiment}: must be one of 1-5")
    if subject < 1:
        raise InvalidArgumentError(f"subject {subject}: must be 1 or more")
    sub = make_subject(subject, seed)
    rng = np.random.default_rng([seed, experiment, subject])
    lay = _layout(experiment, rng)
    target = lay.target
    a = _direction(lay.approach + np.deg2rad(sub.approach_deg))
    strip_dir = _direction(lay.approach)
    half = np.abs(target.rotation()[:2, :2].T @ strip_dir[:2]) @ (target.size[:2] / 2)
    top = target.base + _up(target.size[2])
    grasp = top - a * (half + 0.015) + _up(0.02)
    strip_base = target.base if lay.support is None else lay.support.base
    strip_half = half + 0.035 if lay.support is None else half + 0.06
    strip = Patch(strip_base - strip_dir * strip_half, np.array([0.025, 0.16]), lay.approach,
                  (30, 60, 200))  # fmt: skip
    start = lay.start + sub.start_jitter + _up(0.025)
    waypoint, patch = None, None
    if lay.patch is not None:
        patch = Patch(lay.patch, np.array([0.06, 0.06]), 0.0, (16, 16, 16))
        waypoint = lay.patch + _up(0.035)

    motion_s = sub.motion_s * float(np.linalg.norm(grasp - start)) / 0.30
    motion_s = float(np.clip(motion_s, 2.0 - REST_S - HOLD_S, 4.0 - REST_S - HOLD_S))
    rest_n = round(REST_S * rate_hz)
    n = rest_n + round(motion_s * rate_hz) + round(HOLD_S * rate_hz)
    t = (np.arange(n) - rest_n) / rate_hz
    tau = np.clip(t / motion_s, 0.0, 1.0)
    s = minimum_jerk(tau)
    hand = _hand_path(sub, start, grasp, a, waypoint, s)
    envelope = np.sin(np.pi * tau)[:, None] ** 2
    wobble = np.sin(2 * np.pi * sub.tremor_hz[None, :, None] * t[:, None, None] + sub.tremor_phase)
    hand = hand + sub.tremor_m * envelope * wobble.sum(axis=1) / 3

    rest_dir = np.array([start[0] - sub.shoulder[0], start[1] - sub.shoulder[1], 0.0])
    rest_dir = rest_dir / np.linalg.norm(rest_dir)
    pointing = (1 - s)[:, None] * rest_dir + s[:, None] * a - _up(0.15)
    pointing = pointing / np.linalg.norm(pointing, axis=1, keepdims=True)
    wrist = hand - sub.hand * pointing
    shoulder = sub.shoulder + 0.01 * envelope * np.array([[-0.6, -1.0, -0.3]])
    reach = float(np.max(np.linalg.norm(wrist - shoulder, axis=1)))
    scale = max(1.0, 1.04 * reach / (sub.upper_arm + sub.forearm))
    elbow = _elbow(shoulder, wrist, sub.upper_arm * scale, sub.forearm * scale,
                   np.deg2rad(sub.swivel_deg))  # fmt: skip
    markers_w = np.stack([shoulder, elbow, wrist, hand], axis=1)

    stamps, stamps_right = _stamps(seed, experiment, subject, n, rate_hz)
    return Demonstration(
        experiment=experiment,
        subject=subject,
        seed=seed,
        kind="demonstration",
        calibration=LENSES[lens],
        scene=SceneGeometry(target, lay.support, strip, patch),
        stamps=stamps,
        stamps_right=stamps_right,
        markers=to_camera(markers_w),
        waypoint=to_camera(np.zeros((0, 3)) if waypoint is None else waypoint[None]),
        grasp=to_camera(grasp),
        rest_frames=rest_n,
        rate_hz=float(rate_hz),
    )
