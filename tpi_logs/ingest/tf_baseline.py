"""The stereo baseline from ``/tf_static``, where a driver leaves it out of the right CameraInfo.

A rectified pair's right CameraInfo carries the baseline in ``P[0, 3] = -fx * baseline``.
realsense-ros before 2.2.20 (ROS 1; its PR #1242, 2020; issues #427, #1310) and before 3.2.0
(its ROS 2 wrapper) published the infra2 CameraInfo as a camera of its own: ``P[0, 3] = 0``,
frame ``camera_infra2_optical_frame``, and the baseline only in ``/tf_static``
(``camera_link`` → ``camera_infraN_frame`` → ``camera_infraN_optical_frame``). Releases
2.2.20 to 2.2.24 wrote ``P[0, 3] = +fx * baseline``, the sign of a right camera to the left
of the left one, beside the same ``/tf_static``.

For such a log, ``tf_calibration`` composes the transforms of the log's ``tf_static`` topics
(``tf2_msgs/TFMessage``, a tree read in either direction) between the two CameraInfo frames:
the right camera's optical centre in the left optical frame, in metres. A right ``P[0, 3]`` of 0
takes ``-fx * x`` from it; a positive one is read with its sign turned when ``/tf_static`` puts
the right camera to the right at the same distance (within ``AGREE``). Either is said in a
``Note``. Where ``/tf_static`` cannot give the baseline (no transform between the frames, the
frames not side by side, the right camera to the left), the refusal says why.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tpi_logs.errors import LogError
from tpi_logs.ingest.discover import StreamSet
from tpi_logs.ingest.notes import Note
from tpi_logs.logs import decode
from tpi_logs.logs.read import LogReader, TopicInfo
from tpi_logs.template import CAMERAS, Calibration, StereoCalibration

TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
"""Message types of a transform tree (tf2's and ROS 1 tf's, the same fields)."""
AGREE = 0.05
"""Relative difference of two baselines (a CameraInfo's and ``/tf_static``'s) taken as one."""
MAX_ANGLE_DEG = 1.0
"""Rotation between two optical frames beyond which they are not one rectified pair's."""
MAX_OFF_AXIS = 0.1
"""Share of the baseline the right camera may sit above/below or ahead of the left one."""
TF_BASELINE = "baseline from /tf_static"


@dataclass(frozen=True)
class TfBaseline:
    """The stereo pair with the baseline ``/tf_static`` gives, and the note that says so."""

    stereo: StereoCalibration
    note: Note
    right_info: str  # the right camera's CameraInfo topic, whose P it replaces


def tf_topics(topics: Mapping[str, TopicInfo]) -> list[str]:
    """The log's static transform topics (``/tf_static``, ``/camera/tf_static``, ...)."""
    return [
        name
        for name, info in topics.items()
        if info.msgtype in TF_TYPES and name.rstrip("/").rsplit("/", 1)[-1] == "tf_static"
    ]


def _frame(name: str) -> str:
    return str(name).strip().lstrip("/")  # ROS 1 tf names may start with "/"


def _matrix(transform: Any) -> np.ndarray:
    """The 4x4 pose of a ``geometry_msgs/Transform`` (child frame in parent frame)."""
    t, q = transform.translation, transform.rotation
    x, y, z, w = (float(v) for v in (q.x, q.y, q.z, q.w))
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(n) or n < 1e-9:
        return np.full((4, 4), np.nan)
    x, y, z, w = x / n, y / n, z / n, w / n
    out = np.eye(4)
    out[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    out[:3, 3] = [float(t.x), float(t.y), float(t.z)]
    return out


class _Tree:
    """Transforms between frames, each usable both ways; the path between two by search."""

    def __init__(self) -> None:
        self.edges: dict[str, dict[str, np.ndarray]] = {}

    def add(self, transforms: Iterable[Any]) -> None:
        for stamped in transforms:
            parent, child = _frame(stamped.header.frame_id), _frame(stamped.child_frame_id)
            pose = _matrix(stamped.transform)
            if parent and child and parent != child and np.isfinite(pose).all():
                self.edges.setdefault(parent, {})[child] = pose
                self.edges.setdefault(child, {})[parent] = np.linalg.inv(pose)

    def pose(self, source: str, target: str) -> tuple[np.ndarray, list[str]] | None:
        """The pose of ``target`` in ``source`` and the frames between them (breadth-first)."""
        if source not in self.edges:
            return None
        came: dict[str, str | None] = {source: None}
        queue = [source]
        while queue and target not in came:
            frame = queue.pop(0)
            for nxt in self.edges[frame]:
                if nxt not in came:
                    came[nxt] = frame
                    queue.append(nxt)
        if target not in came:
            return None
        chain = [target]
        while came[chain[-1]] is not None:
            chain.append(came[chain[-1]])  # type: ignore[arg-type]
        chain.reverse()
        pose = np.eye(4)
        for a, b in itertools.pairwise(chain):
            pose = pose @ self.edges[a][b]
        return pose, chain


def _first_calibration(reader: LogReader, topic: str) -> Calibration | None:
    """The topic's first CameraInfo that decodes (the stream pass names a bad one)."""
    for message in reader.messages([topic]):
        try:
            return decode.calibration(reader.decode(message), f"{reader.path}: {topic}")
        except LogError:
            continue
    return None


def tf_calibration(reader: LogReader, streams: StreamSet) -> TfBaseline | None:
    """The log's CameraInfo pair with its baseline taken from ``/tf_static`` (module doc);
    None where the right ``P[0, 3]`` needs none or the log has no static transforms. A
    ``LogError`` when the CameraInfo has no usable baseline and ``/tf_static`` gives none."""
    topics = tf_topics(reader.topics)
    infos = [streams.cameras[c].info for c in CAMERAS]
    if not topics or streams.calibration_files or not all(infos):
        return None
    cals = [_first_calibration(reader, str(topic)) for topic in infos]
    if cals[0] is None or cals[1] is None:
        return None
    left, right = cals
    tx, fx = float(right.P[0, 3]), float(right.P[0, 0])
    if left.P[0, 3] != 0 or tx < 0:
        return None  # a baseline of its own (calibration.normalised reads a left Tx)
    names = f"{left.frame_id or '(no frame id)'} and {right.frame_id or '(no frame id)'}"
    problem, pose = "", None
    if not left.frame_id or not right.frame_id or left.frame_id == right.frame_id:
        problem = f"the two CameraInfo frames ({names}) cannot be told apart in /tf_static"
    else:
        tree = _Tree()
        for message in reader.messages(topics):
            tree.add(getattr(reader.decode(message), "transforms", []))
            pose = tree.pose(_frame(left.frame_id), _frame(right.frame_id))
            if pose is not None:
                break
        if pose is None:
            problem = f"{', '.join(topics)} holds no transform between {names}"
    if pose is not None:
        matrix, chain = pose
        problem = _not_side_by_side(matrix, names)
    if problem:
        sign = "0" if tx == 0 else f"+{tx:g}"
        raise LogError(
            reader.path,
            f"{'zero' if tx == 0 else 'wrong-signed'} baseline: the right camera's P[0,3] is "
            f"{sign} and {problem}; use a stereo calibration (--calibration FILE)",
        )
    assert pose is not None
    matrix, chain = pose
    baseline = float(matrix[0, 3])
    via = " -> ".join(chain)
    if tx == 0:
        text = (
            "the right camera's P[0,3] is 0 (as realsense-ros before 2.2.20, or 3.2.0 for ROS 2, "
            f"publishes infra2's): baseline {baseline:.6g} m taken from /tf_static ({via})"
        )
    else:
        given = tx / fx
        if abs(given - baseline) > AGREE * baseline:
            raise LogError(
                reader.path,
                f"wrong-signed baseline: the right camera's P[0,3] is +{tx:g} ({-given:.6g} m) "
                f"but /tf_static puts it {baseline:.6g} m to the right of the left camera "
                f"({via}); use a stereo calibration (--calibration FILE)",
            )
        text = (
            f"the right camera's P[0,3] is +{tx:g} (the sign realsense-ros 2.2.20 to 2.2.24 "
            f"wrote for infra2), but /tf_static puts it {baseline:.6g} m to the right of the "
            f"left camera ({via}): read with P[0,3] = {-tx:g}"
        )
    P = right.P.copy()
    P[0, 3] = -fx * baseline if tx == 0 else -tx
    stereo = StereoCalibration(left, replace(right, P=P))
    return TfBaseline(stereo, Note(TF_BASELINE, text, None), str(infos[1]))


def _not_side_by_side(pose: np.ndarray, names: str) -> str:
    """Why the pose of the right optical frame in the left one is no rectified pair's ("")."""
    cos = np.clip((np.trace(pose[:3, :3]) - 1) / 2, -1.0, 1.0)
    angle = float(np.degrees(np.arccos(cos)))
    x, y, z = (float(v) for v in pose[:3, 3])
    if angle > MAX_ANGLE_DEG:
        return f"/tf_static turns {names} {angle:.3g} degrees apart (not a rectified pair)"
    if x <= 0:
        return (
            f"/tf_static puts the right camera {abs(x):.6g} m to the left of the left one "
            "(left and right swapped? try --left and --right the other way)"
        )
    if np.hypot(y, z) > MAX_OFF_AXIS * x:
        return (
            f"/tf_static puts the right camera at ({x:.4g}, {y:.4g}, {z:.4g}) m from the left "
            "one, not beside it (not a rectified pair)"
        )
    return ""
