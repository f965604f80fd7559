"""The plan channels built from arrays are the messages built as typestore objects, byte for byte.

The oracle below builds every ``/tpi/plan/<camera>/annotations`` message as rosbags objects,
one ``Point2`` per point, and serialises it with rosbags; the planned log must hold exactly
those bytes, in image and in world space (whose 3-D clouds are projected into each camera).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tpi_logs.logs import LogReader
from tpi_logs.logs.schemas import typestore
from tpi_logs.planning import PlanOptions, run_plan
from tpi_logs.planning.messages import CLOUD_RGBA, CONTROL_RGBA, _marker_rgba, step_clouds
from tpi_logs.planning.task import TaskPlan
from tpi_logs.template import CAMERAS, Calibration
from tpi_logs.vision.undistort import distort_points

ANNOTATIONS = "foxglove_msgs/msg/ImageAnnotations"


def _oracle(plan: TaskPlan, camera: str, cal: Calibration) -> list[bytes]:
    """Every step's annotations as rosbags objects, serialised by rosbags."""
    t = typestore().types

    def color(rgba: tuple[float, ...]) -> object:
        return t["foxglove_msgs/msg/Color"](*rgba)

    point2 = t["foxglove_msgs/msg/Point2"]

    def points2(xy: np.ndarray) -> list[object]:
        """One ``Point2`` per point whose x and y are both finite (``tolist``: Python floats)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return [point2(x=x, y=y) for x, y in xy[np.isfinite(xy).all(axis=1)].tolist()]

    raw = distort_points(plan.paths[camera], cal)
    clouds = [points2(distort_points(c, cal)) for c in step_clouds(plan, camera, cal)]
    corr = plan.correspondences.get(camera)  # none per camera in world space
    control = points2(distort_points(corr.task_points, cal)) if corr else []
    colours = [_marker_rgba(n) for n in plan.marker_names]
    out = []
    for step, stamp in enumerate(plan.stamps):
        sec, nanosec = divmod(int(stamp), 10**9)
        when = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
        shape = t["foxglove_msgs/msg/PointsAnnotation"]
        shapes = [
            shape(timestamp=when, type=3, points=points2(raw[:, m]), outline_color=color(c),
                  outline_colors=[], fill_color=color((0, 0, 0, 0)), thickness=1.0)
            for m, c in enumerate(colours)
        ] + [
            shape(timestamp=when, type=1, points=xy, outline_color=color(rgba), outline_colors=[],
                  fill_color=color(rgba), thickness=size)
            for xy, rgba, size in ((clouds[step], CLOUD_RGBA, 1.0), (control, CONTROL_RGBA, 3.0))
        ]  # fmt: skip
        circles = [
            t["foxglove_msgs/msg/CircleAnnotation"](
                timestamp=when, position=points2(raw[step, m : m + 1])[0], diameter=6.0,
                thickness=1.5, fill_color=color((0, 0, 0, 0)), outline_color=color(c),
            )
            for m, c in enumerate(colours)
            if np.isfinite(raw[step, m]).all()
        ]  # fmt: skip
        label = t["foxglove_msgs/msg/TextAnnotation"](
            timestamp=when, position=t["foxglove_msgs/msg/Point2"](x=4.0, y=12.0),
            text=f"plan {plan.template_id} step {step}", font_size=10.0,
            text_color=color((1, 1, 1, 1)), background_color=color((0, 0, 0, 0.5)),
        )  # fmt: skip
        message = t[ANNOTATIONS](circles=circles, points=shapes, labels=[label])
        out.append(bytes(typestore().serialize_cdr(message, ANNOTATIONS)))
    return out


@pytest.mark.parametrize("space", ["image", "world"])
def test_annotations_are_the_object_built_messages(
    samples: dict[str, Path], store: Path, tmp_path: Path, space: str
) -> None:
    out = tmp_path / f"{space}.mcap"
    done = run_plan(samples["task_exp5_subj02.mcap"], store, PlanOptions(space=space), out_path=out)
    cals = done.plan.calibration.cameras
    with LogReader(out) as reader:
        for camera in CAMERAS:
            topic = f"/tpi/plan/{camera}/annotations"
            written = [bytes(m.raw) for m in reader.messages([topic])]
            expected = _oracle(done.plan, camera, cals[camera])
            assert len(written) == len(done.plan.stamps)
            assert written == expected
            clouds = [len(typestore().deserialize_cdr(w, ANNOTATIONS).points[-2].points)
                      for w in written]  # fmt: skip
            assert min(clouds) > 0  # the candidate clouds are really there
