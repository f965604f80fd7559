"""A ``TaskPlan`` as the messages of the ``/tpi/plan/…`` channels (typestore objects, no I/O).

Overlays (``foxglove_msgs/msg/ImageAnnotations``) are in *raw, distorted* pixels of the image
they are drawn on; control pairs stay in the undistorted, rectified pixels of the convention.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from tpi_logs import __version__
from tpi_logs.imitation.cloud import Cloud
from tpi_logs.imitation.correspond import WORLD, Correspondence
from tpi_logs.logs.cdr import CdrBuilder, float64_bytes
from tpi_logs.logs.messages import header, points
from tpi_logs.logs.schemas import typestore
from tpi_logs.planning.task import TaskPlan
from tpi_logs.template import CAMERAS, MARKER_RGB, Calibration
from tpi_logs.vision.stereo import project
from tpi_logs.vision.undistort import distort_points

GENERATOR = f"tpi-logs {__version__} plan"
ROOT = "/tpi/plan"
CLOUD_RGBA = (1.0, 1.0, 1.0, 0.6)
CONTROL_RGBA = (0.1, 0.6, 1.0, 1.0)


@dataclass(frozen=True)
class Outgoing:
    """One message to write: topic, type, the typestore object (or its CDR bytes), log time."""

    topic: str
    msgtype: str
    message: object  # a typestore object, or ``bytes``: the message already serialised as CDR
    stamp_ns: int


def _t() -> Any:
    return typestore().types


def _marker_rgba(name: str) -> tuple[float, float, float, float]:
    r, g, b = MARKER_RGB.get(name, (255, 255, 255))
    return (r / 255, g / 255, b / 255, 1.0)


def _pose(stamp_ns: int, frame_id: str, xyz: np.ndarray) -> object:
    t = _t()
    pose = t["geometry_msgs/msg/Pose"](
        position=points([xyz])[0], orientation=t["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1)
    )
    return t["geometry_msgs/msg/PoseStamped"](header=header(stamp_ns, frame_id), pose=pose)


def cloud_candidates(cloud: Cloud) -> tuple[np.ndarray, np.ndarray]:
    """``cloud.steps()`` concatenated ``(n, d)`` and the number of candidates of each step
    ``(p,)``: the same coordinates, made from the valid cells alone (a world cloud's box holds
    729 cells per path point, of which about a fifth are candidates)."""
    valid = np.asarray(cloud.valid, dtype=bool)
    *lead, cell = np.nonzero(valid)  # C order: step, marker, cell, as ``steps`` takes them
    points = cloud.grid * (cloud.base[tuple(lead)] + cloud.offsets[cell]).astype(float)
    return points, valid.reshape(len(valid), -1).sum(axis=1)


def step_clouds(
    plan: TaskPlan,
    camera: str,
    cal: Calibration,
    candidates: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[np.ndarray]:
    """The candidate cloud of every step in ``camera``'s undistorted px, all markers together.

    A world-space plan's 3-D candidates are projected into the camera; ``candidates`` are its
    cloud's ``cloud_candidates`` when already made (both cameras draw the one world cloud).
    """
    source = plan.plans.get(camera) or plan.plans[WORLD]
    points, counts = candidates if candidates is not None else cloud_candidates(source.cloud)
    steps = np.split(points, np.cumsum(counts)[:-1])
    return [project(s, cal) if s.shape[-1] == 3 else s for s in steps]


def _finite(xy: np.ndarray) -> np.ndarray:
    """The rows of ``(n, 2)`` pixels whose x and y are both finite (what an overlay can draw)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return xy[np.isfinite(xy).all(axis=1)]


def _points_annotation(
    out: CdrBuilder, stamp_ns: int, kind: int, xy: np.ndarray, rgba: bytes, fill: bytes, size: float
) -> None:
    """One ``PointsAnnotation`` (no per-point colours) into ``out``."""
    out.time(stamp_ns).uint8(kind).structs(xy).float64s(rgba).count(0).float64s(fill)
    out.float64(size)


@dataclass(frozen=True)
class Overlay:
    """What one camera's annotations draw, in its raw px (``dx`` added to every x)."""

    positions: np.ndarray  # (p, m, 2) every marker per step, NaN where not planned
    paths: list[np.ndarray]  # per marker (n, 2): its whole planned path, finite points only
    clouds: list[np.ndarray]  # per step (c, 2): the step's candidate cloud, finite points only
    control: np.ndarray  # (k, 2) the task's control points, finite only
    dx: float = 0.0  # px: where the camera's image starts in the frame drawn on

    def shifted(self, dx: float) -> Overlay:
        """The same overlay drawn ``dx`` px to the right (the right half of a side-by-side
        frame)."""
        move = np.array([dx, 0.0])
        return Overlay(
            self.positions + move,
            [p + move for p in self.paths],
            [c + move for c in self.clouds],
            self.control + move,
            self.dx + dx,
        )


def overlay(
    plan: TaskPlan,
    camera: str,
    cal: Calibration,
    candidates: tuple[np.ndarray, np.ndarray] | None = None,
) -> Overlay:
    """``camera``'s planned paths, step clouds and control points in its raw px.

    ``candidates``: as for ``step_clouds``.
    """
    raw = distort_points(plan.paths[camera], cal)  # (p, m, 2)
    clouds = step_clouds(plan, camera, cal, candidates)
    sizes = [len(c) for c in clouds]
    flat = distort_points(np.concatenate(clouds) if clouds else np.zeros((0, 2)), cal)
    raw_clouds = np.split(flat, np.cumsum(sizes)[:-1]) if clouds else []
    corr = plan.correspondences.get(camera)
    control = distort_points(corr.task_points, cal) if corr is not None else np.zeros((0, 2))
    return Overlay(
        raw,
        [_finite(raw[:, m]) for m in range(raw.shape[1])],
        [_finite(c) for c in raw_clouds],
        _finite(control),
    )


def annotations(plan: TaskPlan, camera: str, drawn: Overlay) -> Iterator[Outgoing]:
    """Per step: every marker's planned path, the step's cloud and positions, the task's control
    points, in raw px of ``camera`` (its ``overlay``, ``drawn``), stamped along the plan's
    timeline, on ``/tpi/plan/<camera>/annotations``.

    Each message is ``foxglove_msgs/msg/ImageAnnotations`` built as CDR bytes from the arrays
    (the paths and control points every step repeats are made once per camera).
    ``side_by_side_annotations`` draws both cameras on a side-by-side frame.
    """
    yield from _image_annotations(plan, f"{ROOT}/{camera}/annotations", [drawn])


def side_by_side_annotations(plan: TaskPlan, overlays: dict[str, Overlay]) -> Iterator[Outgoing]:
    """Both cameras' ``annotations`` in one message per step, on
    ``/tpi/plan/side_by_side/annotations``, for a task whose frames hold both cameras side by
    side (``plan.side_by_side``): the left camera's shapes as they are, then the right
    camera's moved right by the left half's width (``calibration.left.width`` px, the width of
    either half), so that overlaid on the side-by-side topic both halves are drawn in place.

    ``overlays``: each camera's ``overlay`` (unshifted); same stamps as the per-camera channels.
    """
    shift = float(plan.calibration.left.width)
    drawn = [overlays["left"], overlays["right"].shifted(shift)]
    yield from _image_annotations(plan, f"{ROOT}/side_by_side/annotations", drawn)


def _image_annotations(plan: TaskPlan, topic: str, overlays: list[Overlay]) -> Iterator[Outgoing]:
    """One ``ImageAnnotations`` per step of the plan holding every overlay's shapes in turn
    (circles, then points, then labels, each overlay's in its order)."""
    colours = [float64_bytes(*_marker_rgba(n)) for n in plan.marker_names]
    clear, cloud_rgba, control_rgba = (
        float64_bytes(*c) for c in ((0, 0, 0, 0), CLOUD_RGBA, CONTROL_RGBA)
    )
    white, shade = float64_bytes(1, 1, 1, 1), float64_bytes(0, 0, 0, 0.5)
    for step, stamp in enumerate(plan.stamps):
        when = int(stamp)
        out = CdrBuilder()
        seen = [
            [m for m in range(len(colours)) if np.isfinite(o.positions[step, m]).all()]
            for o in overlays
        ]
        out.count(sum(map(len, seen)))  # circles: the step's marker positions
        for o, marks in zip(overlays, seen, strict=True):
            for m in marks:
                out.time(when).float64s(o.positions[step, m].astype("<f8").tobytes())
                out.float64(6.0).float64(1.5).float64s(clear).float64s(colours[m])
        out.count(len(overlays) * (len(colours) + 2))  # points: paths, the cloud, control
        for o in overlays:
            for m, rgba in enumerate(colours):
                _points_annotation(out, when, 3, o.paths[m], rgba, clear, 1.0)
            _points_annotation(out, when, 1, o.clouds[step], cloud_rgba, cloud_rgba, 1.0)
            _points_annotation(out, when, 1, o.control, control_rgba, control_rgba, 3.0)
        out.count(len(overlays))  # labels
        for o in overlays:
            out.time(when).float64s(float64_bytes(4.0 + o.dx, 12.0))
            out.string(f"plan {plan.template_id} step {step}")
            out.float64(10.0).float64s(white).float64s(shade)
        yield Outgoing(topic, "foxglove_msgs/msg/ImageAnnotations", out.data(), when)


def path_messages(plan: TaskPlan, frame_id: str, prefix: str = ROOT) -> Iterator[Outgoing]:
    """The hand's 3-D path as one ``nav_msgs/msg/Path`` and a ``PoseStamped`` per step."""
    hand = plan.path_3d[:, plan.hand]
    steps = [
        (int(s), xyz) for s, xyz in zip(plan.stamps, hand, strict=True) if np.isfinite(xyz).all()
    ]
    poses = [_pose(s, frame_id, xyz) for s, xyz in steps]
    start = int(plan.stamps[0])
    path = _t()["nav_msgs/msg/Path"](header=header(start, frame_id), poses=poses)
    yield Outgoing(f"{prefix}/path", "nav_msgs/msg/Path", path, start)
    for pose, (stamp, _) in zip(poses, steps, strict=True):
        yield Outgoing(f"{prefix}/pose", "geometry_msgs/msg/PoseStamped", pose, stamp)


def control_pairs(plan: TaskPlan, frame_id: str) -> Iterator[Outgoing]:
    """The control point pairs the plans used (IPA pairs appended), one message per camera."""
    for name, p in plan.plans.items():
        roles = _roles(plan.correspondences[name], len(p.control_source))
        d = p.control_source.shape[1]
        pad = (lambda a: np.hstack([a, np.zeros((len(a), 1))])) if d == 2 else (lambda a: a)
        message = _t()["tpi_msgs/msg/ControlPairs"](
            header=header(int(plan.stamps[0]), frame_id if name == WORLD else ""),
            camera="" if name == WORLD else name,
            template_points=points(pad(p.control_source)),
            task_points=points(pad(p.control_target)),
            roles=roles,
        )
        yield Outgoing(
            f"{ROOT}/{name}/control_pairs",
            "tpi_msgs/msg/ControlPairs",
            message,
            int(plan.stamps[0]),
        )


def _roles(corr: Correspondence, k: int) -> np.ndarray:
    """Roles of the k pairs: the correspondence's, then WAYPOINT for pairs IPA added."""
    roles = np.full(k, 2, np.uint8)  # Role.WAYPOINT
    n = min(k, len(corr.roles))
    roles[:n] = corr.roles[:n]
    return roles


def plan_info(plan: TaskPlan, topic: str = f"{ROOT}/info") -> Outgoing:
    """Provenance, parameters and metrics of the plan (``tpi_msgs/msg/PlanInfo``)."""
    o = plan.options
    world = plan.space == "world"
    names = sorted(plan.metrics)
    message = _t()["tpi_msgs/msg/PlanInfo"](
        header=header(int(plan.stamps[0]), ""),
        template_id=plan.template_id,
        generator=GENERATOR,
        space=plan.space,
        lam=float(o.lam),
        radius=float(o.world_radius if world else o.radius),
        grid=round(o.world_grid * 1000 if world else o.grid),
        route=o.route,
        evidence=plan.evidence,
        confidence=float(plan.confidence),
        k=int(min(plan.k.values())),
        ipa_iterations=int(plan.ipa_iterations),
        converged=bool(plan.converged),
        warnings=list(plan.warnings),
        metric_names=names,
        metric_values=np.array([plan.metrics[n] for n in names], dtype=np.float64),
        parameters_json=json.dumps(plan.parameters(), sort_keys=True),
    )
    return Outgoing(topic, "tpi_msgs/msg/PlanInfo", message, int(plan.stamps[0]))


def markers_3d(plan: TaskPlan, frame_id: str) -> Iterator[Outgoing]:
    """Every planned marker in 3-D per step (``tpi_msgs/msg/TrackedMarkers``, metres)."""
    t = _t()
    for stamp, xyz in zip(plan.stamps, plan.path_3d, strict=True):
        seen = np.isfinite(xyz).all(1)
        message = t["tpi_msgs/msg/TrackedMarkers"](
            header=header(int(stamp), frame_id),
            names=list(plan.marker_names),
            positions=points(np.where(seen[:, None], xyz, 0.0)),
            visible=seen,
            rectified=True,
        )
        yield Outgoing(f"{ROOT}/markers", "tpi_msgs/msg/TrackedMarkers", message, int(stamp))


def plan_messages(plan: TaskPlan) -> Iterator[Outgoing]:
    """All new channels of a plan, its alternatives under ``/tpi/plan/alternatives/<rank>``.

    ``/tpi/plan/<camera>/annotations`` per camera (``annotations``); a task whose frames hold
    both cameras side by side (``plan.side_by_side``) also gets
    ``/tpi/plan/side_by_side/annotations`` (``side_by_side_annotations``), the one overlay
    Foxglove can draw on that topic.
    """
    cals = plan.calibration.cameras
    frame = plan.calibration.left.frame_id or "stereo_left_optical"
    yield plan_info(plan)
    yield from control_pairs(plan, frame)
    yield from path_messages(plan, frame)
    yield from markers_3d(plan, frame)
    world = plan.plans.get(WORLD)
    candidates = cloud_candidates(world.cloud) if world is not None else None
    overlays = {
        camera: overlay(
            plan, camera, cals[camera], candidates if camera not in plan.plans else None
        )
        for camera in CAMERAS
    }
    for camera in CAMERAS:
        yield from annotations(plan, camera, overlays[camera])
    if plan.side_by_side:
        yield from side_by_side_annotations(plan, overlays)
    for rank, alternative in enumerate(plan.alternatives, start=2):
        prefix = f"{ROOT}/alternatives/{rank}"
        yield plan_info(alternative, f"{prefix}/info")
        yield from path_messages(alternative, frame, prefix)
