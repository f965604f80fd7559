"""Logs of stereo demonstrations → templates; task logs → scenes (paper, V-C)."""

from tpi_logs.ingest.build import Reading, read_log, read_scene, template_of
from tpi_logs.ingest.config import IngestConfig, load_config
from tpi_logs.ingest.reduce import Track
from tpi_logs.ingest.run import Outcome, ingest_log, ingest_paths

__all__ = [
    "IngestConfig",
    "Outcome",
    "Reading",
    "Track",
    "ingest_log",
    "ingest_paths",
    "load_config",
    "read_log",
    "read_scene",
    "template_of",
]
