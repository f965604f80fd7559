"""Reading and writing logs (MCAP, ROS 2 bags, ROS 1 bags) under the tpi-logs log contract."""

from tpi_logs.logs.schemas import msgdef, typestore
from tpi_logs.logs.write import LogFormat, LogWriter

__all__ = ["LogFormat", "LogWriter", "msgdef", "typestore"]
