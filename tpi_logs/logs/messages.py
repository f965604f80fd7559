"""Small builders of standard ROS 2 message parts (typestore objects), shared by every writer."""

from __future__ import annotations

import numpy as np

from tpi_logs.logs.schemas import typestore


def time_msg(stamp_ns: int) -> object:
    """``builtin_interfaces/msg/Time`` of a stamp in nanoseconds."""
    sec, nanosec = divmod(int(stamp_ns), 10**9)
    return typestore().types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def header(stamp_ns: int, frame_id: str) -> object:
    """``std_msgs/msg/Header`` at ``stamp_ns`` in ``frame_id``."""
    return typestore().types["std_msgs/msg/Header"](stamp=time_msg(stamp_ns), frame_id=frame_id)


def points(xyz: np.ndarray) -> list[object]:
    """``geometry_msgs/msg/Point`` per row of an (n, 3) array."""
    point = typestore().types["geometry_msgs/msg/Point"]
    return [point(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(xyz, float)]
