"""One log → a ``Template`` (a demonstration) or a ``Scene`` (a task): read, reduce, assemble."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import warnings as python_warnings
from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from tpi_logs.errors import LogError
from tpi_logs.ingest.calibration import CalibrationFiles, load_calibration
from tpi_logs.ingest.config import IngestConfig
from tpi_logs.ingest.discover import (
    COMPRESSED,
    IMAGE,
    Overrides,
    StreamSet,
    discover,
    require_stereo,
)
from tpi_logs.ingest.notes import Note
from tpi_logs.ingest.reduce import NEVER_FOUND, Track, motion_onset, track_of
from tpi_logs.ingest.scene import scene_of
from tpi_logs.ingest.stream import Observations, observe
from tpi_logs.ingest.tf_baseline import TF_BASELINE, tf_calibration
from tpi_logs.logs import decode
from tpi_logs.logs.compressed import MAX_IMAGE_SIZE
from tpi_logs.logs.read import LogReader
from tpi_logs.template import Labels, Provenance, Scene, StereoCalibration, Template, hand_index
from tpi_logs.vision.units import rectified_px

UNKNOWN = Labels(0, 0, 0)
NOT_A_DEMONSTRATION = "a task scene (DemoInfo kind 'task'), not a demonstration"


class SceneWarning(UserWarning):
    """A task scene read with something missing that a demonstration could not do without."""


@dataclass
class Reading:
    """A log read and reduced: what both ingest and ``read_scene`` start from."""

    streams: StreamSet
    observations: Observations
    track: Track
    labels: Labels
    onset: int | None  # first step of the motion, None if the hand never moves
    warnings: list[Note] = field(default_factory=list)
    settings: str = ""  # JSON of the settings that shaped it (see ``settings_of``)


def settings_of(
    config: IngestConfig, streams: StreamSet, calibration: StereoCalibration | None = None
) -> str:
    """Canonical JSON of every setting that shapes a template read with ``config``.

    The topics and marker source are taken as resolved (``streams``), not as given, so naming
    the topics discovery would pick anyway is no new setting; everything else in the config
    (pairing, colour classes, gap rule, ...) is taken whole, so a setting added to
    ``IngestConfig`` later is covered without a change here. The frame size limit is left
    out: it refuses logs but never changes a template. A calibration read from files counts
    by what the files say (``calibration``: every number of both cameras; or the log's pair with
    the baseline ``/tf_static`` gives), not where they lie:
    an edited file is a new setting, the same file moved or renamed is not.
    """
    settings = {
        f.name: getattr(config, f.name) for f in dataclasses.fields(config) if f.name != "overrides"
    }
    # a frame size limit only refuses logs, it never changes a template
    settings["stream"] = dataclasses.replace(config.stream, max_image_size=MAX_IMAGE_SIZE)
    settings["streams"] = dataclasses.replace(streams, calibration_files=())
    if calibration is not None:
        settings["calibration_files"] = calibration
    return json.dumps(_plain(settings), sort_keys=True, separators=(",", ":"))


def _plain(value: object) -> object:
    """``value`` as JSON-ready data: dataclasses as dicts, tuples as lists, the rest as text."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return repr(value)


def template_identity(content_hash: str, settings: str) -> str:
    """The identity of a template: its log content and the settings it was read with (sha256)."""
    return hashlib.sha256(f"{content_hash}\0{settings}".encode()).hexdigest()


def log_kind(path: Path, config: IngestConfig | None = None) -> tuple[str, Labels | None]:
    """``(kind, labels)`` from the log's DemoInfo alone (``("", None)`` without one): cheap."""
    config = config or IngestConfig()
    with LogReader(Path(path)) as reader:
        streams = discover(Path(path), reader.topics, config.overrides)
        if streams.demo_info is not None:
            for message in reader.messages([streams.demo_info]):
                return decode.labels(reader.decode(message))
    return "", None


def probe_encodings(reader: LogReader) -> Callable[[str], str | None]:
    """``probe(topic)``: the encoding of the topic's first image message (None if unreadable)."""

    def probe(topic: str) -> str | None:
        if reader.topics[topic].msgtype not in (IMAGE, COMPRESSED):
            return None
        try:
            for message in reader.messages([topic]):
                return decode.encoding_of(reader.decode(message))
        except LogError:
            return None  # the stream pass reports a broken message with its own words
        return None

    return probe


def select_streams(
    reader: LogReader, config: IngestConfig | None = None
) -> tuple[StreamSet, CalibrationFiles | None]:
    """Discover the streams of an open log (probing image encodings) and check them.

    Calibration files of the config are read here; a Kalibr camchain's ``rostopic`` entries
    name the image topics unless the user named them. Raises ``LogError`` (or
    ``CalibrationFileError``) with the one-line reason ingest would give.
    """
    config = config or IngestConfig()
    overrides = config.overrides
    files = load_calibration(overrides.calibration) if overrides.calibration else None
    if files is not None and not _cameras_named(overrides):
        named = {s: t for s, t in files.topics.items() if t in reader.topics}
        if len(named) == 2 and named["left"] == named["right"]:  # one side-by-side topic
            overrides = Overrides(side_by_side=named["left"]).merged(overrides)
        elif len(named) == 2:
            overrides = Overrides(**named).merged(overrides)
    streams = discover(reader.path, reader.topics, overrides, probe=probe_encodings(reader))
    require_stereo(reader.path, streams, reader.topics)
    return streams, files


def _cameras_named(overrides: Overrides) -> bool:
    """Whether the user named the cameras' image topics (``--left/--right/--side-by-side``),
    which a calibration file's ``rostopic`` names then do not replace."""
    return bool(overrides.left or overrides.right or overrides.side_by_side)


def read_log(
    path: Path,
    config: IngestConfig | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    essential: Collection[str] | None = None,
    max_pairs: int | None = None,
    compiled: bool | None = None,
) -> Reading:
    """Discover, stream and reduce one log; ``progress(done, total)`` counts messages.

    ``essential`` markers (all when None) must be found; see ``track_of``. ``max_pairs`` reads
    only the first stereo pairs (``info``). ``compiled``: markers by the compiled kernel or
    its numpy twin, the same positions (None: by the log's size, see ``stream.observe``).
    """
    config = config or IngestConfig()
    path = Path(path)
    with threadpool_limits(1, user_api="blas"):  # small products: threads only cost here
        return _read_log(path, config, progress, essential, max_pairs, compiled)


def _read_log(
    path: Path,
    config: IngestConfig,
    progress: Callable[[int, int], None] | None,
    essential: Collection[str] | None,
    max_pairs: int | None,
    compiled: bool | None,
) -> Reading:
    with LogReader(path) as reader:
        streams, files = select_streams(reader, config)
        absent = _absent_file_topics(files, config.overrides, reader.topics, streams)
        total = sum(reader.topics[t].count for t in streams.topics())
        report = (lambda n: progress(n, total)) if progress else None
        given = files.stereo if files is not None else None
        from_tf = tf_calibration(reader, streams) if given is None else None
        obs = observe(
            reader,
            streams,
            config.stream,
            progress=report,
            max_pairs=max_pairs,
            calibration=given or (from_tf.stereo if from_tf else None),
            compiled=compiled,
        )
    names = config.stream.marker_names
    track, warnings = track_of(
        path,
        obs.stamps,
        obs.markers,
        obs.calibration,
        names,
        rectified=obs.rectified,
        max_gap=config.max_gap,
        essential=essential,
    )
    unpaired = sum(obs.unpaired.values())
    if unpaired:
        text = (
            f"{obs.unpaired['left']} left and {obs.unpaired['right']} right frames had no partner "
            f"within {obs.tolerance_ns / 1e6:g} ms"
        )
        warnings.insert(0, Note("frames without a stereo partner", text, unpaired))
    warnings[:0] = obs.notes
    if from_tf is not None:
        warnings.insert(0, from_tf.note)
    if absent is not None:
        warnings.insert(0, absent)
    baseline = obs.calibration.baseline
    if baseline > MAX_BASELINE_M:
        text = (
            f"baseline {baseline:g} m: a stereo camera's is centimetres, so the calibration is "
            "likely in millimetres (3-D paths and metrics are then 1000x too large); recalibrate "
            "with the target's size in metres"
        )
        warnings.insert(0, Note(IMPLAUSIBLE_BASELINE, text, None))
    if obs.labels is None:
        text = "no /tpi/demo_info: labels unknown (experiment, subject, trial = 0)"
        warnings.insert(0, Note("no DemoInfo (labels 0)", text, None))
    threshold = rectified_px(config.stream.onset_px, obs.calibration.left)
    onset = motion_onset(track, threshold_px=threshold, hand=config.stream.hand)
    settings = settings_of(config, streams, given or (from_tf.stereo if from_tf else None))
    return Reading(streams, obs, track, obs.labels or UNKNOWN, onset, warnings, settings)


def _absent_file_topics(
    files: CalibrationFiles | None,
    overrides: Overrides,
    topics: Collection[str],
    streams: StreamSet,
) -> Note | None:
    """The note for a Kalibr camchain whose ``rostopic`` names are not in the log while no topic
    was named by the user: the cameras were then found by discovery, which the user should know
    (the camchain may belong to another recording)."""
    if files is None or not files.topics or _cameras_named(overrides):
        return None
    absent = sorted({t for t in files.topics.values() if t not in topics})
    if not absent:
        return None
    chosen = dict.fromkeys(cam.image for cam in streams.cameras.values() if cam.image)
    text = (
        f"the calibration file names {', '.join(absent)}, not in this log: the cameras are "
        f"{' and '.join(chosen)}, found by their names (name them with --left/--right)"
    )
    return Note(CALIBRATION_TOPICS_ABSENT, text, None)


CALIBRATION_TOPICS_ABSENT = "calibration file's topics absent"

MAX_BASELINE_M = 5.0
"""A baseline beyond this many metres is taken for a calibration in another unit (a warning)."""
IMPLAUSIBLE_BASELINE = "implausible baseline"
SCENE_WARNINGS = (NEVER_FOUND, IMPLAUSIBLE_BASELINE, CALIBRATION_TOPICS_ABSENT, TF_BASELINE)
"""The notes ``plan`` shows of a task log (``task_scene_of``)."""


def _start(track: Track) -> tuple[dict[str, np.ndarray], np.ndarray]:
    return {c: p[0].copy() for c, p in track.paths.items()}, track.path_3d[0].copy()


def template_of(reading: Reading) -> tuple[Template, list[Note]]:
    """The ``Template`` of a demonstration; a log without motion or a task log is a LogError."""
    obs, track = reading.observations, reading.track
    if obs.kind == "task":
        raise LogError(obs.path, NOT_A_DEMONSTRATION)
    if reading.onset is None:
        raise LogError(obs.path, "no motion: the hand marker never leaves its start position")
    start, start_3d = _start(track)
    hand = hand_index(track.marker_names)
    scene, warnings = scene_of(
        obs.rest_images,
        obs.calibration,
        start,
        start_3d,
        goal_3d=track.path_3d[-1, hand],
        waypoints_msg=obs.waypoints,
    )
    provenance = Provenance(
        source=str(obs.path),
        topics=reading.streams.topics(),
        t_start=obs.t_start,
        t_end=obs.t_end,
        content_hash=template_identity(obs.content_hash, reading.settings),
    )
    template = Template(
        scene=scene,
        labels=reading.labels,
        provenance=provenance,
        marker_names=track.marker_names,
        stamps=track.stamps,
        paths=track.paths,
        path_3d=track.path_3d,
        reprojection_error=track.reprojection_error,
    )
    return template, reading.warnings + warnings


def read_scene(
    path: Path,
    config: IngestConfig | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[Scene, Track | None, Labels]:
    """The task scene of a log (the arm at rest at its first frame), for ``plan``.

    If the log also holds a motion (the hand leaves its start), its ``Track`` is returned as
    the human path for metrics; otherwise None. Labels are UNKNOWN (0) without ``DemoInfo``.
    Only the hand must be seen: any other marker never found (an anchor such as the shoulder,
    or the elbow hidden at rest) is NaN in the scene's start and a ``SceneWarning``.
    """
    config = config or IngestConfig()
    hand = config.stream.marker_names[config.stream.hand]
    return task_scene_of(read_log(path, config, progress=progress, essential=(hand,)))


def task_scene_of(reading: Reading) -> tuple[Scene, Track | None, Labels]:
    """``read_scene`` of a log already read (with only the hand essential): the scene, the
    human track if the hand moves, the labels; markers never found and an implausible stereo
    baseline are ``SceneWarning``s."""
    obs, track = reading.observations, reading.track
    for note in reading.warnings:
        if note.label in SCENE_WARNINGS:
            python_warnings.warn(f"{obs.path}: {note}", SceneWarning, stacklevel=3)
    start, start_3d = _start(track)
    scene, _ = scene_of(
        obs.rest_images, obs.calibration, start, start_3d, waypoints_msg=obs.waypoints
    )
    return scene, track if reading.onset is not None else None, reading.labels
