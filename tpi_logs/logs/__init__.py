"""Reading and writing logs (MCAP, ROS 2 bags, ROS 1 bags) under the tpi-logs log contract."""

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tpi_logs.logs.formats import LogFormat, Schema
    from tpi_logs.logs.read import LogReader, Message, TopicInfo, detect_format
    from tpi_logs.logs.schemas import msgdef, typestore
    from tpi_logs.logs.write import LogWriter

_HOME = {
    "LogFormat": "formats", "Schema": "formats",
    "LogReader": "read", "Message": "read", "TopicInfo": "read", "detect_format": "read",
    "msgdef": "schemas", "typestore": "schemas",
    "LogWriter": "write",
}  # fmt: skip
"""Where each name lives: imported on first use, so that a command that only reads logs (``info``,
``ingest``, ``view``) does not import the writing of them (mcap's writer reads its package
metadata, ~60 ms of CPU)."""


def __getattr__(name: str) -> Any:
    if name in _HOME:  # the import statement's machinery (-X importtime lists it)
        return getattr(__import__(f"tpi_logs.logs.{_HOME[name]}", fromlist=[name]), name)
    raise AttributeError(f"module 'tpi_logs.logs' has no attribute {name!r}")


__all__ = [
    "LogFormat",
    "LogReader",
    "LogWriter",
    "Message",
    "Schema",
    "TopicInfo",
    "detect_format",
    "msgdef",
    "typestore",
]
