"""A synthetic stereo world that records the paper's five grasping experiments as logs.

``world`` is geometry and kinematics (pure numpy), ``render`` makes the pixels, ``record`` writes
the messages of the log contract into MCAP, ROS 2 and ROS 1 logs.
"""

from tpi_logs.sample.record import sample_jobs, write_log, write_logs, write_sample_set
from tpi_logs.sample.render import Renderer, render
from tpi_logs.sample.world import Demonstration, make_demonstration

__all__ = [
    "Demonstration",
    "Renderer",
    "make_demonstration",
    "render",
    "sample_jobs",
    "write_log",
    "write_logs",
    "write_sample_set",
]
