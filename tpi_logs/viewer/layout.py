"""Entity paths, timelines, colours and the blueprint every viewer function agrees on."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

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


LEGEND = "legend"
"""The entity of the legend document (static markdown): what each colour and symbol means."""
FACTS = "facts"
"""Root of the facts documents (``facts/<space>``): a plan's numbers as a table, not a series."""


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def legend_markdown() -> str:
    """The key to every colour and symbol the viewer draws (markdown)."""
    rows = [
        *((f"marker **{n}**", "dot and track tail", MARKER_RGB[n]) for n in MARKERS),
        ("ground truth (toggle `ground_truth`)", "white dots", GROUND_TRUTH_COLOUR),
        ("template path (the demonstration imitated)", "line", PLAN_COLOURS["template"]),
        ("mapped path (template warped into the task)", "line, dot per step",
         PLAN_COLOURS["mapped"]),
        ("route (the plan)", "line; the step's dots in marker colours", PLAN_COLOURS["route"]),
        ("candidate cloud of the step", "small grey dots", PLAN_COLOURS["cloud"]),
        ("control pairs: template point → task point", "segments (hover: pair number)",
         PLAN_COLOURS["mapped"]),
        ("control points of the task", "dots", PLAN_COLOURS["route"]),
        ("IPA iteration `ipa/<i>`", "lines in marker colours, one per re-warp", OTHER_COLOUR),
        ("waypoint (radius: its tolerance)", "black disc", PLAN_COLOURS["waypoints"]),
        ("obstacle (radius: size + margin)", "red disc / sphere", PLAN_COLOURS["obstacles"]),
        *((f"scene feature: {r.name.lower()}", "dot (template view)", ROLE_COLOURS[int(r)])
          for r in Role),
    ]  # fmt: skip
    lines = [
        "# Legend",
        "",
        "| what | drawn as | colour |",
        "| --- | --- | --- |",
        *(f"| {what} | {shape} | {_hex(rgb)} {tuple(rgb)} |" for what, shape, rgb in rows),
        "",
        "Camera panels: raw (distorted) pixels, the plan drawn on the frames. `plan/<camera>`: "
        "the planner's rectified pixels. 3-D: metres in the left optical frame (x right, "
        "y down, z forward). Labels are hidden where they would overlap: hover a point for "
        "its name.",
    ]
    return "\n".join(lines) + "\n"


def log_legend(rec: rr.RecordingStream) -> None:
    """The legend document, static, at ``LEGEND``."""
    rec.log(LEGEND, rr.TextDocument(legend_markdown(), media_type=rr.MediaType.MARKDOWN),
            static=True)  # fmt: skip


def log_facts(rec: rr.RecordingStream, name: str, title: str, rows: Iterable[tuple[str, str]],
              notes: Iterable[str] = ()) -> str:  # fmt: skip
    """A table of facts (name, value) as a static markdown document ``facts/<name>``."""
    entity = f"{FACTS}/{name}"
    lines = [f"# {title}", "", "| | |", "| --- | --- |"]
    lines += [f"| {key} | {value} |" for key, value in rows]
    lines += ["", *(f"- {note}" for note in notes)]
    rec.log(entity, rr.TextDocument("\n".join(lines) + "\n", media_type=rr.MediaType.MARKDOWN),
            static=True)  # fmt: skip
    return entity


def blueprint(
    *,
    cameras: Iterable[str] = (),
    plan_spaces: Iterable[str] = (),
    facts: Iterable[str] = (),
    series: bool = False,
    image_sizes: Mapping[str, tuple[int, int]] | None = None,
) -> rrb.Blueprint:
    """The layout: what the recording holds, nothing else; the legend always.

    Left column: the ``cameras`` that have frames side by side (each zoomed to its image,
    ``image_sizes`` (width, height) px), below them the 3-D view with the ``plan_spaces`` as
    tabs (side by side on top when there is no camera). Right column: the legend and each
    ``facts`` document as tabs, the time series (``series``: per-step metrics such as the
    reprojection error) and the text log.
    """
    sizes = dict(image_sizes or {})
    camera_views = [
        rrb.Spatial2DView(
            origin=camera_entity(c),
            name=f"{c} camera",
            visual_bounds=(
                rrb.VisualBounds2D(x_range=[0, sizes[c][0]], y_range=[0, sizes[c][1]])
                if c in sizes
                else None
            ),
        )
        for c in cameras
    ]
    plan_views = [rrb.Spatial2DView(origin=s, name=_space_name(s)) for s in plan_spaces]
    world = rrb.Spatial3DView(origin="world", name="3-D")
    if camera_views:
        main = rrb.Vertical(rrb.Horizontal(*camera_views), rrb.Tabs(world, *plan_views),
                            row_shares=[3, 2])  # fmt: skip
    elif plan_views:
        main = rrb.Vertical(rrb.Horizontal(*plan_views), world, row_shares=[3, 2])
    else:
        main = world
    notes = rrb.Tabs(
        rrb.TextDocumentView(origin=LEGEND, name="legend"),
        *(rrb.TextDocumentView(origin=f, name=f.removeprefix(f"{FACTS}/")) for f in facts),
        active_tab=1 if facts else 0,
    )
    side = [notes]
    if series:
        side.append(rrb.TimeSeriesView(origin="metrics", name="per-step metrics"))
    side.append(rrb.TextLogView(origin="log", name="log"))
    column = rrb.Vertical(*side, row_shares=[3, 2, 1][: len(side)] if series else [3, 1])
    return rrb.Blueprint(
        rrb.Horizontal(main, column, column_shares=[3, 1]),
        rrb.BlueprintPanel(state="collapsed"),  # the room goes to the cameras
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=FRAME),
    )


def _space_name(space: str) -> str:
    """A tab title: ``plan/left`` → ``left plan (rectified px)``."""
    kind, _, camera = space.partition("/")
    return f"{camera} {kind} (rectified px)" if camera else space
