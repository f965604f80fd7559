"""The ingest config file (TOML): topics, marker colour classes, pairing and gap settings.

```toml
[topics]            # any of: left right left_info right_info left_markers right_markers
left = "/cam/left/image_raw"  # side_by_side: one topic of both cameras, split in halves
[markers]
source = "auto"     # auto | images | tracker
max_gap_frames = 5  # default: as many frames as 0.25 s at the log's frame rate
[markers.colours]   # name = [r, g, b], proximal to distal; the path marker is "hand" or the last
hand = [220, 40, 210]
[pairing]
tolerance_ms = 8.0  # default: 0.4 x the frame period measured from the log's first stamps
[images]
max_size = [8192, 8192]  # largest [width, height] of a frame; larger ones are refused undecoded
[calibration]       # instead of CameraInfo: one Kalibr camchain, or a ROS YAML per camera
files = ["left.yaml", "right.yaml"]   # relative to this file
```
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from tpi_logs.errors import InvalidArgumentError, TpiError
from tpi_logs.ingest.discover import Overrides
from tpi_logs.ingest.stream import StreamOptions
from tpi_logs.vision.markers import ColourClass

MAX_TOLERANCE_MS = 1000.0
"""Largest ``--pair-tolerance-ms``: frames a second apart are no stereo pair."""
MAX_SIDE = 65535
"""Largest width or height ``[images] max_size`` may allow (a JPEG's own limit)."""


@dataclass(frozen=True)
class IngestConfig:
    """Everything a user can set about reading a log."""

    overrides: Overrides = field(default_factory=Overrides)
    stream: StreamOptions = field(default_factory=StreamOptions)
    max_gap: int | None = None  # frames; None: ``reduce.MAX_GAP_S`` at the log's frame rate


_SECTIONS = {"topics", "markers", "pairing", "images", "calibration"}
_TOPIC_KEYS = {f.name for f in fields(Overrides)} - {"marker_source", "calibration"}


def _unknown(where: Path, section: str, got: dict[str, Any], allowed: set[str]) -> None:
    extra = sorted(set(got) - allowed)
    if extra:
        raise TpiError(f"{where}: unknown key(s) in [{section}]: {', '.join(extra)}")


def _kind(value: Any) -> str:
    """The TOML name of a value's type, for messages."""
    names = {bool: "a boolean", int: "an integer", float: "a number", str: "a string"}
    names |= {list: "an array", dict: "a table"}
    return names.get(type(value), type(value).__name__)


def _table(where: Path, name: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise TpiError(f"{where}: [{name}] must be a table, not {_kind(value)} ({value!r})")
    return value


def _integer(where: Path, name: str, value: Any, low: int, high: int) -> int:
    """An integer in [low, high]; a boolean is not one (TOML ``true`` is not 1)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise TpiError(f"{where}: {name} must be an integer, not {_kind(value)} ({value!r})")
    if not low <= value <= high:
        raise TpiError(f"{where}: {name} = {value} is outside {low}..{high}")
    return value


def _positive(where: Path, name: str, value: Any, high: float) -> float:
    """A finite number in (0, high]; NaN, infinities and booleans are refused."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TpiError(f"{where}: {name} must be a number, not {_kind(value)} ({value!r})")
    if not math.isfinite(value) or not 0 < value <= high:
        raise TpiError(f"{where}: {name} = {value} must be a finite number in (0, {high:g}]")
    return float(value)


def _colour(where: Path, name: str, value: Any) -> ColourClass:
    ok = isinstance(value, list) and len(value) == 3
    if not ok or not all(
        isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in value
    ):
        raise TpiError(
            f"{where}: markers.colours.{name} must be [r, g, b] with 0-255 integers, not {value!r}"
        )
    return ColourClass.around(name, (value[0], value[1], value[2]))


MAX_GAP_LIMIT = 100_000
SOURCES = ("auto", "images", "tracker")


def load_config(path: Path) -> IngestConfig:
    """Read a config file; an unreadable file, an unknown key or a value of the wrong type or
    range is a one-line ``TpiError`` naming the file and the key."""
    import tomllib  # here: only a command given --config parses TOML

    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TpiError(f"{path}: config file not found") from None
    except OSError as exc:
        raise TpiError(f"{path}: cannot read the config ({exc.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise TpiError(f"{path}: not a TOML config ({exc})") from None
    _unknown(path, "top level", data, _SECTIONS)
    topics = _table(path, "topics", data.get("topics", {}))
    markers = _table(path, "markers", data.get("markers", {}))
    pairing = _table(path, "pairing", data.get("pairing", {}))
    images = _table(path, "images", data.get("images", {}))
    calibration = _table(path, "calibration", data.get("calibration", {}))
    _unknown(path, "topics", topics, _TOPIC_KEYS)
    _unknown(path, "calibration", calibration, {"files"})
    files = calibration.get("files", [])
    if isinstance(files, str):
        files = [files]
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise TpiError(f"{path}: calibration.files must be a list of file names")
    here = Path(path).parent
    files = tuple(str(here / f) for f in files)
    _unknown(path, "markers", markers, {"source", "max_gap_frames", "colours"})
    _unknown(path, "pairing", pairing, {"tolerance_ms"})
    _unknown(path, "images", images, {"max_size"})
    for key, value in topics.items():
        if not isinstance(value, str) or not value:
            raise TpiError(
                f"{path}: topics.{key} must be a topic name (a string), not {_kind(value)} "
                f"({value!r})"
            )
    source = markers.get("source", "auto")
    if source not in SOURCES:
        raise TpiError(
            f"{path}: markers.source must be one of {', '.join(SOURCES)}, not {source!r}"
        )
    overrides = Overrides(**topics, marker_source=source, calibration=files)
    stream = StreamOptions()
    if "colours" in markers:
        colours = _table(path, "markers.colours", markers["colours"])
        classes = tuple(_colour(path, n, v) for n, v in colours.items())
        if not classes:
            raise TpiError(f"{path}: [markers.colours] names no marker")
        stream = StreamOptions(classes=classes)
    if "tolerance_ms" in pairing:
        tolerance = _positive(
            path, "pairing.tolerance_ms", pairing["tolerance_ms"], MAX_TOLERANCE_MS
        )
        stream = replace(stream, tolerance_ns=round(tolerance * 1e6))
    if "max_size" in images:
        size = images["max_size"]
        ok = isinstance(size, list) and len(size) == 2
        if not ok or not all(type(v) is int and 0 < v <= MAX_SIDE for v in size):
            raise TpiError(
                f"{path}: images.max_size must be [width, height] with integers 1-{MAX_SIDE}"
            )
        stream = replace(stream, max_image_size=(size[0], size[1]))
    max_gap = markers.get("max_gap_frames")
    if max_gap is not None:
        max_gap = _integer(path, "markers.max_gap_frames", max_gap, 0, MAX_GAP_LIMIT)
    return IngestConfig(overrides, stream, max_gap)


def config_from_options(
    path: Path | None,
    left: str | None,
    right: str | None,
    marker_source: str = "auto",
    pair_tolerance_ms: float | None = None,
    calibration: Sequence[Path | str] = (),
    side_by_side: str | None = None,
) -> IngestConfig:
    """The config file (if any) with the command line's ``--left/--right/--side-by-side/
    --markers`` and ``--pair-tolerance-ms`` on top; ``calibration`` files replace the config's
    ``[calibration] files`` when given."""
    base = load_config(path) if path is not None else IngestConfig()
    given = Overrides(
        left=left,
        right=right,
        side_by_side=side_by_side,
        marker_source=marker_source,
        calibration=tuple(str(c) for c in calibration),
    )
    stream = base.stream
    if pair_tolerance_ms is not None:
        if not 0 < pair_tolerance_ms <= MAX_TOLERANCE_MS:  # NaN and inf fail too
            raise InvalidArgumentError(
                f"--pair-tolerance-ms {pair_tolerance_ms!r}: must be a number of milliseconds "
                f"in (0, {MAX_TOLERANCE_MS:g}]"
            )
        stream = replace(stream, tolerance_ns=round(pair_tolerance_ms * 1e6))
    return IngestConfig(base.overrides.merged(given), stream, base.max_gap)
