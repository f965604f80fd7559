"""Which frame a message belongs to, and the stereo pairs of one frame's markers."""

from __future__ import annotations

from bisect import bisect_right

import numpy as np

from tpi_logs.ingest.pairing import FALLBACK_TOLERANCE_NS, PERIOD_FRACTION
from tpi_logs.template import CAMERAS, Calibration, StereoCalibration
from tpi_logs.vision.stereo import triangulate
from tpi_logs.vision.undistort import undistort_points


class FrameClock:
    """Frame indices from header stamps: image messages open frames, the rest join the nearest.

    A stamp within ``tolerance`` of a frame's stamp belongs to it (left/right jitter, a camera
    some milliseconds behind the other). ``tolerance_ns`` None measures it as ingest does:
    ``PERIOD_FRACTION`` of the frame period seen so far (``FALLBACK_TOLERANCE_NS`` before two
    frames). An image of a ``source`` (topic) that the newest frame lacks joins that frame
    within the tolerance (before a measured period is known: always), so the second camera's image
    never opens a frame of its own. A non-image message stamped after the last frame belongs
    to a frame still to come, counted on at the frame rate seen so far (the next one when its
    image has not arrived yet; the planned steps of an output log that outlast the task's
    frames). Keeps one integer per frame.
    """

    def __init__(self, tolerance_ns: int | None = None) -> None:
        self.given = tolerance_ns
        self.starts: list[int] = []
        self.sources: set[str] = set()  # the images of the newest frame

    @property
    def tolerance(self) -> int:
        """Stamps this close to a frame's belong to it (ns)."""
        if self.given is not None:
            return self.given
        if len(self.starts) < 2:
            return FALLBACK_TOLERANCE_NS
        period = (self.starts[-1] - self.starts[0]) / (len(self.starts) - 1)
        return round(PERIOD_FRACTION * period)

    def frame(self, stamp: int, *, opens: bool, source: str | None = None) -> int:
        """The frame index of a message stamped ``stamp``; ``opens`` for image messages of
        ``source``."""
        starts = self.starts
        joins = opens and source is not None and starts and source not in self.sources
        unknown = self.given is None and len(starts) < 2  # no period measured yet
        if joins and (unknown or abs(stamp - starts[-1]) <= self.tolerance):
            self.sources.add(source)
            return len(starts) - 1
        if (
            not starts
            or stamp > starts[-1] + self.tolerance
            or (opens and source is not None and source in self.sources)
        ):
            if opens:
                starts.append(stamp)
                self.sources = {source} if source is not None else set()
                return len(starts) - 1
            if len(starts) < 2:
                return len(starts)
            period = (starts[-1] - starts[0]) / (len(starts) - 1)
            return len(starts) - 1 + max(round((stamp - starts[-1]) / period), 1)
        return max(bisect_right(starts, stamp + self.tolerance) - 1, 0)


class StereoFrames:
    """Pairs per-frame 2-D markers of the two cameras and triangulates each complete pair.

    Holds only the last few frames, so a camera that drops frames costs no memory.
    """

    KEEP = 4

    def __init__(self) -> None:
        self.calibrations: dict[str, Calibration] = {}
        self.pending: dict[int, dict[str, np.ndarray]] = {}

    def add(self, camera: str, frame: int, raw: np.ndarray, *, rectified: bool = False
            ) -> np.ndarray | None:  # fmt: skip
        """Add (m, 2) pixels of ``camera`` at ``frame``; the (m, 3) points once both are in."""
        cal = self.calibrations.get(camera)
        if camera not in CAMERAS or cal is None:
            return None
        views = self.pending.setdefault(frame, {})
        views[camera] = raw if rectified else undistort_points(raw, cal)
        for old in [f for f in self.pending if f < frame - self.KEEP]:
            del self.pending[old]
        if len(views) < len(CAMERAS) or len(views["left"]) != len(views["right"]):
            return None
        del self.pending[frame]
        stereo = StereoCalibration(self.calibrations["left"], self.calibrations["right"])
        return triangulate(views["left"], views["right"], stereo)[0]
