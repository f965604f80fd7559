"""The options several commands share, declared once: the store, ``--json``, the log selection
(``--left/--right/--side-by-side/--config/--calibration/--markers/--pair-tolerance-ms``), the
cloud radius and the route."""

import functools
import inspect
import typing
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from tpi_logs.choices import MARKER_SOURCES, ROUTES, check

if TYPE_CHECKING:  # the commands import what they use: `--help` loads neither numpy nor rich
    from tpi_logs.store import TemplateStore


def default_store_path() -> Path:
    """The store of ``--store`` when it is not given (see ``tpi_logs.store``)."""
    from tpi_logs.store import default_store_path as default

    return default()


StoreOption = Annotated[
    Path | None,
    typer.Option(
        "--store",
        help="Template store file (default: $TPI_LOGS_STORE, else "
        "$XDG_DATA_HOME/tpi-logs/templates.sqlite).",
        show_default=False,
    ),
]
JsonOption = Annotated[bool, typer.Option("--json", help="Print JSON for scripts.")]

ConfigOption = Annotated[
    Path | None,
    typer.Option("--config", help="Log config file (TOML): topics, colours, pairing, calibration."),
]
LeftOption = Annotated[
    str | None,
    typer.Option(
        "--left",
        metavar="TOPIC",
        help="Left camera image topic (found by name when not given: README, Your own rig).",
    ),
]
RightOption = Annotated[
    str | None,
    typer.Option(
        "--right",
        metavar="TOPIC",
        help="Right camera image topic (found by name when not given: README, Your own rig).",
    ),
]
SideBySideOption = Annotated[
    str | None,
    typer.Option(
        "--side-by-side",
        metavar="TOPIC",
        help="One image topic holding both cameras side by side (left half: left camera), "
        "split into the stereo pair.",
    ),
]
CalibrationOption = Annotated[
    list[Path] | None,
    typer.Option(
        "--calibration",
        metavar="FILE",
        help="Calibration instead of CameraInfo: a Kalibr camchain, or a ROS camera YAML per "
        "camera (repeat: left, then right).",
    ),
]
MarkersOption = Annotated[
    str,
    typer.Option(
        "--markers",
        help="Where markers come from: "
        + ", ".join(MARKER_SOURCES)
        + " (auto: tracker when the log has TrackedMarkers topics and no images, else images: "
        "colour markers found in the frames).",
    ),
]
PairToleranceOption = Annotated[
    float | None,
    typer.Option(
        "--pair-tolerance-ms",
        metavar="MS",
        help="Left/right stamps this close are a stereo pair (default: 0.4 x the frame period).",
    ),
]

RadiusOption = Annotated[
    float | None,
    typer.Option(
        "--radius",
        help="Candidate cloud radius around each mapped point (image space, px; default 2; "
        "plan --space world uses 4 mm).",
        show_default=False,
    ),
]
RouteOption = Annotated[
    str,
    typer.Option(
        "--route", help="How the path is routed through the clouds: " + " or ".join(ROUTES) + "."
    ),
]


SELECTION: tuple[tuple[str, Any, Any], ...] = (
    ("left", LeftOption, None),
    ("right", RightOption, None),
    ("side_by_side", SideBySideOption, None),
    ("config", ConfigOption, None),
    ("calibration", CalibrationOption, None),
    ("markers", MarkersOption, "auto"),
    ("pair_tolerance_ms", PairToleranceOption, None),
)
"""The log-selection options: (parameter, its ``Annotated`` option, its default)."""


def log_selection(command: Callable[..., None]) -> Callable[..., None]:
    """Give a command that reads logs the log-selection options, declared and parsed here once.

    The command declares a keyword-only ``selection: IngestConfig`` instead of the options; its
    ``--help`` shows ``--left``, ``--right``, ``--side-by-side``, ``--config``,
    ``--calibration``, ``--markers`` and ``--pair-tolerance-ms`` after its own options, and it is
    called with them parsed (the config file read, the marker source checked) into
    ``selection``.
    """
    # typer reads each option from its parameter's ``Annotated`` (evaluated: this module's
    # annotations are strings); ``selection`` is the command's, not typer's
    hints = typing.get_type_hints(command, include_extras=True, localns={"IngestConfig": Any})
    own = [
        p.replace(annotation=hints[p.name])
        for p in inspect.signature(command).parameters.values()
        if p.name != "selection"
    ]
    added = [
        inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=option)
        for name, option, default in SELECTION
    ]

    @functools.wraps(command)
    def parsed(*args: Any, **kwargs: Any) -> None:
        from tpi_logs.ingest.config import config_from_options

        chosen = {name: kwargs.pop(name, default) for name, _, default in SELECTION}
        kwargs["selection"] = config_from_options(
            chosen["config"],
            chosen["left"],
            chosen["right"],
            check("marker_source", chosen["markers"], MARKER_SOURCES),
            chosen["pair_tolerance_ms"],
            chosen["calibration"] or (),
            chosen["side_by_side"],
        )
        command(*args, **kwargs)

    parsed.__signature__ = inspect.Signature(own + added)  # type: ignore[attr-defined]
    parsed.__annotations__ = {p.name: p.annotation for p in own + added}
    return parsed


def open_store(store: Path | None) -> "TemplateStore":
    from tpi_logs.store import TemplateStore

    return TemplateStore(store or default_store_path(), create=False)
