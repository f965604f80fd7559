"""Pair left and right frames by stamp, streaming: each frame is held only until decided.

The pairing tolerance defaults to ``PERIOD_FRACTION`` of the frame period, measured from the
first stamps of the log, so a rig's frame rate (15-60 Hz and beyond) and a right camera some
milliseconds behind the left need no setting; an explicit tolerance replaces it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Generic, TypeVar

import numpy as np

T = TypeVar("T")

PERIOD_FRACTION = 0.4
"""Default tolerance: left and right stamps less than 0.4 frame periods apart are one pair
(20 ms at 20 Hz, 6.7 ms at 60 Hz). Below one half, a frame can never be nearer to the other
camera's next frame than to its own partner."""

FALLBACK_TOLERANCE_NS = 5_000_000
"""The tolerance when no frame period can be measured (fewer than two frames per camera)."""

PERIOD_FRAMES = 5
"""Stamps per camera the frame period is measured from (the median of their differences)."""


def frame_period(stamps: list[int] | np.ndarray) -> int | None:
    """Median positive difference of increasing ``stamps`` (ns), None with fewer than two."""
    steps = np.diff(np.asarray(stamps, dtype=np.int64))
    steps = steps[steps > 0]
    return int(np.median(steps)) if steps.size else None


@dataclass
class StampPairer(Generic[T]):
    """Merge two stamp-ordered streams into pairs whose stamps differ by at most ``tolerance``.

    Push frames as they arrive (any interleaving); pairs come out as soon as they are certain.
    A frame is unpaired when the other camera has moved past it by more than the tolerance.
    Each camera's stamps must not decrease (as a camera driver publishes them). At most
    ``max_pending`` frames wait per camera, so a log whose other camera falls silent stays small
    in memory; the oldest waiting frame beyond that counts as unpaired.

    ``tolerance`` None (the default) measures it: ``PERIOD_FRACTION`` times the smaller of the
    two cameras' frame periods over their first ``PERIOD_FRAMES`` stamps. Until both cameras
    have that many (or the log ends: :meth:`finish`), frames wait and no pair comes out.
    """

    tolerance: int | None = None
    max_pending: int = 256
    unpaired: dict[str, int] = field(default_factory=lambda: {"left": 0, "right": 0})
    period: int | None = None  # ns, the measured frame period (None until measured or if given)
    _queues: dict[str, deque[tuple[int, T]]] = field(
        default_factory=lambda: {"left": deque(), "right": deque()}
    )
    _first: dict[str, list[int]] = field(default_factory=lambda: {"left": [], "right": []})

    def _measure(self, *, final: bool) -> None:
        first = self._first
        full = all(len(v) >= PERIOD_FRAMES for v in first.values())
        crowded = any(len(q) > self.max_pending for q in self._queues.values())
        if not (full or crowded or final):
            return
        periods = [p for p in (frame_period(v) for v in first.values()) if p is not None]
        self.period = min(periods) if periods else None
        self.tolerance = (
            round(PERIOD_FRACTION * self.period) if self.period else FALLBACK_TOLERANCE_NS
        )

    def push(self, side: str, stamp: int, item: T) -> list[tuple[int, T, T]]:
        """Add one frame of ``side``; return the ``(left stamp, left, right)`` pairs now certain."""
        self._queues[side].append((stamp, item))
        if len(self._first[side]) < PERIOD_FRAMES:
            self._first[side].append(stamp)
        if self.tolerance is None:
            self._measure(final=False)
            if self.tolerance is None:
                return []
        pairs = self._pairs()
        queue = self._queues[side]
        while len(queue) > self.max_pending:
            queue.popleft()
            self.unpaired[side] += 1
        return pairs

    def _pairs(self) -> list[tuple[int, T, T]]:
        assert self.tolerance is not None
        pairs: list[tuple[int, T, T]] = []
        left, right = self._queues["left"], self._queues["right"]
        while left and right:
            (tl, il), (tr, ir) = left[0], right[0]
            if abs(tl - tr) <= self.tolerance:
                left.popleft()
                right.popleft()
                pairs.append((tl, il, ir))
            elif tl < tr:
                left.popleft()
                self.unpaired["left"] += 1
            else:
                right.popleft()
                self.unpaired["right"] += 1
        return pairs

    def offset(self) -> int | None:
        """How much later (ns) the right camera's first frames come than the left frames nearest
        them, the median; None before both cameras have a frame. A fixed offset beyond the
        tolerance is two cameras that are not synchronised."""
        left, right = self._first["left"], self._first["right"]
        if not left or not right:
            return None
        lefts = np.asarray(left, dtype=np.int64)
        nearest = [int(r - lefts[np.argmin(np.abs(lefts - r))]) for r in right]
        return int(np.median(nearest))

    def finish(self, *, end: bool = True) -> list[tuple[int, T, T]]:
        """The last pairs; the frames still waiting at the end of the log count as unpaired.

        ``end`` False: the reading stops before the log ends (``info``'s look at its first
        frames), so a waiting frame's partner may still come (a camera logged later than the
        other); those frames are dropped without being counted.
        """
        if self.tolerance is None:
            self._measure(final=True)
        pairs = self._pairs()
        for side, queue in self._queues.items():
            self.unpaired[side] += len(queue) if end else 0
            queue.clear()
        return pairs
