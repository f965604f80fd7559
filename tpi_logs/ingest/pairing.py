"""Pair left and right frames by header stamp, streaming: each frame is held only until decided."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Generic, TypeVar

T = TypeVar("T")

DEFAULT_TOLERANCE_NS = 5_000_000
"""Left and right frames whose header stamps differ by at most 5 ms are one stereo pair."""


@dataclass
class StampPairer(Generic[T]):
    """Merge two stamp-ordered streams into pairs whose stamps differ by at most ``tolerance``.

    Push frames as they arrive (any interleaving); pairs come out as soon as they are certain.
    A frame is unpaired when the other camera has moved past it by more than the tolerance.
    Each camera's stamps must not decrease (as a camera driver publishes them). At most
    ``max_pending`` frames wait per camera, so a log whose other camera falls silent stays small
    in memory; the oldest waiting frame beyond that counts as unpaired.
    """

    tolerance: int = DEFAULT_TOLERANCE_NS
    max_pending: int = 256
    unpaired: dict[str, int] = field(default_factory=lambda: {"left": 0, "right": 0})
    _queues: dict[str, deque[tuple[int, T]]] = field(
        default_factory=lambda: {"left": deque(), "right": deque()}
    )

    def push(self, side: str, stamp: int, item: T) -> list[tuple[int, T, T]]:
        """Add one frame of ``side``; return the ``(left stamp, left, right)`` pairs now certain."""
        self._queues[side].append((stamp, item))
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
        queue = self._queues[side]
        if len(queue) > self.max_pending:
            queue.popleft()
            self.unpaired[side] += 1
        return pairs

    def finish(self) -> None:
        """Count the frames still waiting at the end of the log as unpaired."""
        for side, queue in self._queues.items():
            self.unpaired[side] += len(queue)
            queue.clear()
