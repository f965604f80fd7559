"""What ``tpi-logs info LOG`` shows: every topic with its type and count, what ingest uses, and
what ingest will do with the log.

The prediction runs ingest's own reading (discovery, decoding, calibration, pairing, markers,
triangulation) on the first ``CHECK_PAIRS`` stereo pairs. When those fail, the whole log is
read to be sure (a marker may appear later), so a refusal is always ingest's own refusal. What
only the rest of the log can show (a corrupt frame further on, a hand that never moves) is
left to ingest.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from tpi_logs.errors import LogError
from tpi_logs.ingest.build import NOT_A_DEMONSTRATION, log_kind, read_log, select_streams
from tpi_logs.ingest.config import IngestConfig
from tpi_logs.ingest.discover import IGNORED_PREFIXES, StreamSet, discover
from tpi_logs.ingest.notes import Note
from tpi_logs.ingest.run import FAILED, INGESTED, SKIPPED, failure_reason
from tpi_logs.logs.read import LogReader, TopicInfo

CHECK_PAIRS = 20
"""Stereo pairs ``info`` reads to predict ingest (1 s at 20 Hz; the whole log if it fails)."""


@dataclass(frozen=True)
class Prediction:
    """What ingest will do with a log, from ingest's own reading of its first frames."""

    status: str  # INGESTED (will be), SKIPPED (a task scene) or FAILED, as ``run.Outcome``
    reason: str  # why it is skipped or fails, "" otherwise
    pairs: int  # stereo pairs read for the prediction (0: none could be read)
    tolerance_ns: int = 0  # the pairing tolerance ingest will use
    period_ns: int | None = None  # the frame period it was measured from
    clock: str = ""  # "header" stamps or "log" time
    notes: tuple[Note, ...] = ()  # the warnings those frames gave


@dataclass(frozen=True)
class TopicUse:
    """One topic and what tpi-logs does with it."""

    topic: TopicInfo
    use: str  # e.g. "left images (markers and scene)", "ignored (ground truth)", "not used"


@dataclass(frozen=True)
class LogInfo:
    """A log as discovery sees it."""

    path: Path
    format: str
    start_ns: int
    end_ns: int
    topics: list[TopicUse]
    streams: StreamSet | None
    problem: str  # why ingest would refuse the log, "" if it would not
    prediction: Prediction | None = None  # None when discovery already failed


def predict(path: Path, config: IngestConfig | None = None) -> Prediction:
    """What ingest will do with ``path``: read its first frames as ingest does (module doc)."""
    config = config or IngestConfig()
    try:
        kind, _ = log_kind(path, config)
        essential = None
        if kind == "task":  # ingest skips it; plan reads it needing only the hand
            essential = (config.stream.marker_names[config.stream.hand],)
        try:
            reading = read_log(path, config, essential=essential, max_pairs=CHECK_PAIRS)
        except LogError:
            reading = read_log(path, config, essential=essential)  # to be sure: all frames
    except Exception as exc:  # ingest's FAILED, with ingest's words
        return Prediction(FAILED, failure_reason(exc), 0)
    obs = reading.observations
    status, reason = (SKIPPED, NOT_A_DEMONSTRATION) if kind == "task" else (INGESTED, "")
    return Prediction(
        status,
        reason,
        len(obs.stamps),
        obs.tolerance_ns,
        obs.period_ns,
        obs.clock,
        tuple(reading.warnings),
    )


def describe(path: Path, config: IngestConfig | None = None, *, check: bool = True) -> LogInfo:
    """Open the log, discover its streams and (``check``) predict what ingest will do."""
    config = config or IngestConfig()
    path = Path(path)
    streams: StreamSet | None = None
    problem = ""
    with LogReader(path) as reader:
        topics, fmt = reader.topics, str(reader.format)
        start, end = reader.start_ns, reader.end_ns
        try:
            streams = discover(path, topics, config.overrides)  # what to show if checks fail
            streams, _ = select_streams(reader, config)  # probes encodings, reads calibration
        except LogError as exc:
            problem = exc.problem
    prediction = None
    if check and not problem:
        prediction = predict(path, config)
        if prediction.status == FAILED:
            problem = prediction.reason
    used = streams.usage() if streams else {}
    rows = []
    for name in sorted(topics):
        if name in used:
            use = used[name]
        elif name.startswith("/tpi/plan"):
            use = "plan output (not read by ingest; the plan is summarised below)"
        elif name.startswith(IGNORED_PREFIXES):
            use = "ignored (ground truth)"
        else:
            use = "not used"
        rows.append(TopicUse(topics[name], use))
    return LogInfo(path, fmt, start, end, rows, streams, problem, prediction)
