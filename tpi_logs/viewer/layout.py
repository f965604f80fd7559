"""Entity paths, timelines, colours and the blueprint every viewer function agrees on."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from tpi_logs.template import MARKER_RGB, MARKERS, Role

APPLICATION_ID = "tpi-logs"
STAMP = "stamp"  # timestamp timeline: header stamps (ns); rerun reserves "log_time" for itself
FRAME = "frame"  # sequence timeline: frame index of a log, step index of a template or plan

OTHER_COLOUR = (200, 200, 200)
"""The colour of a marker the sample world does not have (``MARKER_RGB`` names the others)."""
GROUND_TRUTH_COLOUR = (255, 255, 255)
ROLE_COLOURS: dict[int, tuple[int, int, int]] = {
    Role.TARGET: (255, 140, 0),
    Role.START: (0, 200, 255),
    Role.WAYPOINT: (20, 20, 20),
    Role.BACKGROUND: (130, 130, 130),
    Role.OBSTACLE: (255, 0, 0),
}
PLAN_COLOURS: dict[str, tuple[int, int, int]] = {
    "template": (150, 150, 255),
    "mapped": (255, 200, 0),
    "cloud": (120, 120, 120),
    "route": (0, 255, 120),
    "waypoints": (20, 20, 20),
    "obstacles": (255, 0, 0),
}


def marker_colour(name: str) -> tuple[int, int, int]:
    """The display colour of a marker, by name: the sample world's, the one it is detected by."""
    return MARKER_RGB.get(name, OTHER_COLOUR)


def marker_names(count: int, names: Iterable[str] = ()) -> list[str]:
    """Names for ``count`` markers: the given ones, else ``MARKERS`` for four, else ``m<i>``."""
    names = list(names)
    if len(names) == count:
        return names
    if count == len(MARKERS):
        return list(MARKERS)
    return [f"m{i}" for i in range(count)]


def set_step_time(rec: rr.RecordingStream, frame: int, stamp_ns: int) -> None:
    """Put the following log calls at one frame index and one header stamp."""
    rec.set_time(FRAME, sequence=int(frame))
    rec.set_time(STAMP, timestamp=np.datetime64(int(stamp_ns), "ns"))


def camera_entity(camera: str) -> str:
    """The entity that holds a camera's transform and pinhole: ``world/rig/<camera>``."""
    return f"world/rig/{camera}"


def blueprint(
    *,
    cameras: Iterable[str] = ("left", "right"),
    plan_spaces: Iterable[str] = (),
) -> rrb.Blueprint:
    """Cameras side by side on top, the 3-D view and the metrics below; plans as 2-D tabs."""
    camera_views = [rrb.Spatial2DView(origin=camera_entity(c), name=f"{c} camera") for c in cameras]
    plan_views = [rrb.Spatial2DView(origin=space, name=space) for space in plan_spaces]
    top = camera_views + plan_views
    bottom = [
        rrb.Spatial3DView(origin="world", name="3-D"),
        rrb.Vertical(
            rrb.TimeSeriesView(origin="metrics", name="metrics"),
            rrb.TextLogView(origin="log", name="log"),
            row_shares=[2, 1],
        ),
    ]
    rows = [rrb.Horizontal(*top), rrb.Horizontal(*bottom)] if top else [rrb.Horizontal(*bottom)]
    return rrb.Blueprint(rrb.Vertical(*rows), collapse_panels=False)
