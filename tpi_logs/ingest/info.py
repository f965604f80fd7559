"""What ``tpi-logs info LOG`` shows: every topic with its type and count, and what ingest uses."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from tpi_logs.errors import LogError
from tpi_logs.ingest.config import IngestConfig
from tpi_logs.ingest.discover import IGNORED_PREFIXES, StreamSet, discover, require_stereo
from tpi_logs.logs.read import LogReader, TopicInfo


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


def describe(path: Path, config: IngestConfig | None = None) -> LogInfo:
    """Open the log (summary only, no message is read) and discover its streams."""
    config = config or IngestConfig()
    path = Path(path)
    with LogReader(path) as reader:
        topics, fmt = reader.topics, str(reader.format)
        start, end = reader.start_ns, reader.end_ns
    streams: StreamSet | None = None
    problem = ""
    try:
        streams = discover(path, topics, config.overrides)
        require_stereo(path, streams, topics)
    except LogError as exc:
        problem = exc.problem
    used = streams.usage() if streams else {}
    rows = []
    for name in sorted(topics):
        if name in used:
            use = used[name]
        elif name.startswith(IGNORED_PREFIXES):
            use = "ignored (ground truth, plan output)"
        else:
            use = "not used"
        rows.append(TopicUse(topics[name], use))
    return LogInfo(path, fmt, start, end, rows, streams, problem)
