"""Logs of stereo demonstrations → templates; task logs → scenes (paper, V-C)."""

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tpi_logs.ingest.build import Reading, read_log, read_scene, template_of
    from tpi_logs.ingest.config import IngestConfig, load_config
    from tpi_logs.ingest.reduce import Track
    from tpi_logs.ingest.run import Outcome, ingest_log, ingest_paths

_HOME = {
    "Reading": "build", "read_log": "build", "read_scene": "build", "template_of": "build",
    "IngestConfig": "config", "load_config": "config",
    "Track": "reduce",
    "Outcome": "run", "ingest_log": "run", "ingest_paths": "run",
}  # fmt: skip
"""Where each name lives: imported on first use, so that importing one submodule (``config``, as
the command line does for its options) imports only what that submodule needs."""


def __getattr__(name: str) -> Any:
    if name in _HOME:  # the import statement's machinery (-X importtime lists it)
        return getattr(__import__(f"tpi_logs.ingest.{_HOME[name]}", fromlist=[name]), name)
    raise AttributeError(f"module 'tpi_logs.ingest' has no attribute {name!r}")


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
