"""Reading and writing logs (MCAP, ROS 2 bags, ROS 1 bags) under the tpi-logs log contract."""

from tpi_logs.logs.formats import LogFormat, Schema
from tpi_logs.logs.read import LogReader, Message, TopicInfo, detect_format
from tpi_logs.logs.schemas import msgdef, typestore
from tpi_logs.logs.write import LogWriter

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
